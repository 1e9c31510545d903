"""DexMove skills: task-level primitives (e.g. "move object to pose") built on the hardware interfaces.

Skills see only :mod:`hardware.interfaces` and the DexMove stack, never a concrete driver.
"""

"""DexMove application layer: the DexMove stack (synthesis, tactile processing, networks) and the
application shell (CLI, TUI, rig construction from configs)."""

__version__ = "0.1.0"

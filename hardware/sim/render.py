"""Offscreen rendering backend selection for MuJoCo.

MuJoCo picks the OpenGL backend of ``mujoco.Renderer`` from ``MUJOCO_GL`` when it is first imported.
:func:`ensure_backend` sets the headless default ``egl`` before that happens unless the user chose
one (``osmesa`` is the software fallback: ``MUJOCO_GL=osmesa``). The interactive viewer
(``mujoco.viewer``) opens its own window and does not depend on this setting.
"""

from __future__ import annotations

import os
import sys

HEADLESS_BACKENDS = ("egl", "osmesa")
DEFAULT_BACKEND = "egl"


def ensure_backend() -> str:
    """On Linux, set ``MUJOCO_GL`` to :data:`DEFAULT_BACKEND` if unset and mujoco is not imported yet
    (elsewhere MuJoCo's platform default, e.g. CGL on macOS, already renders offscreen); return it."""
    if "MUJOCO_GL" not in os.environ and "mujoco" not in sys.modules and sys.platform.startswith("linux"):
        os.environ["MUJOCO_GL"] = DEFAULT_BACKEND
    return os.environ.get("MUJOCO_GL", "")

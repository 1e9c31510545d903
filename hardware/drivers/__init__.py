"""Real hardware drivers behind the :mod:`hardware.interfaces`, and their protocol-level stand-ins.

Nothing here imports a vendor library at import time: ``franky`` (Franka) and ``pyrealsense2``
(RealSense) are imported when a device connects, through :func:`hardware.optional.require`, and the
names below are loaded on first access. Drivers are picked by type name from a hardware configuration
file (:mod:`hardware.drivers.config`, :mod:`hardware.drivers.registry`); ``build_hardware_rig`` turns a
configuration into a :class:`~hardware.rig.Rig`.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "AllegroCanHand": "allegro_can",
    "AllegroCanConfig": "allegro_can",
    "AllegroFirmwareSim": "allegro_firmware_sim",
    "FrankaArm": "franka",
    "FrankaConfig": "franka",
    "RealSenseCamera": "realsense",
    "RealSenseConfig": "realsense",
    "ArucoTracker": "aruco",
    "ArucoTrackerConfig": "aruco",
    "WallClock": "clock",
    "HardwareConfig": "config",
    "load_hardware_config": "config",
    "build_hardware_rig": "build",
    "DRIVERS": "registry",
    "resolve_driver": "registry",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'hardware.drivers' has no attribute {name!r}; exports: {', '.join(__all__)}")
    return getattr(importlib.import_module(f"{__name__}.{module}"), name)


def __dir__() -> list[str]:
    return __all__

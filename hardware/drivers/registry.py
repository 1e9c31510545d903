"""Driver registry: (role, type name) in a hardware configuration -> the class that implements it.

Entries name their class as ``"module:Class"`` and are imported only when resolved, so listing them
needs no vendor library and a driver module that is not installed yet fails only when it is used. An
entry without ``:Class`` names a module whose driver class is discovered: the one subclass of the role's
interface defined in it (the tactile USB driver is wired this way).
"""

from __future__ import annotations

import importlib
import inspect
from dataclasses import dataclass
from typing import Literal

from ..errors import RegistryError
from ..interfaces import Arm, DepthCamera, Hand, ObjectTracker, TactileSensor

Role = Literal["arm", "hand", "camera", "tactile", "tracker"]

ROLE_INTERFACES: dict[str, type] = {"arm": Arm, "hand": Hand, "camera": DepthCamera, "tactile": TactileSensor,
                                    "tracker": ObjectTracker}


@dataclass(frozen=True)
class DriverEntry:
    role: Role
    type_name: str
    target: str
    summary: str
    library: str | None = None
    """The vendor library (an importable module) the driver needs at connect time; None: only DexMove's own."""


DRIVERS: dict[tuple[str, str], DriverEntry] = {
    (e.role, e.type_name): e
    for e in (
        DriverEntry("arm", "franka_fr3", "hardware.drivers.franka:FrankaArm", "Franka FR3 via franky-control",
                    "franky"),
        DriverEntry("hand", "allegro_v4_can", "hardware.drivers.allegro_can:AllegroCanHand",
                    "Allegro Hand V4 over CAN (python-can)", "can"),
        DriverEntry("camera", "realsense", "hardware.drivers.realsense:RealSenseCamera", "RealSense D4xx via pyrealsense2",
                    "pyrealsense2"),
        DriverEntry("tactile", "tactile_usb", "hardware.drivers.tactile_usb",
                    "vision-based tactile fingertips on USB cameras (OpenCV)", "cv2"),
        DriverEntry("tracker", "aruco", "hardware.drivers.aruco:ArucoTracker", "ArUco markers on the objects", "cv2"),
    )
}


def driver_types(role: str) -> list[str]:
    return sorted(t for r, t in DRIVERS if r == role)


def resolve_driver(role: str, type_name: str) -> type:
    """The driver class for ``type_name`` in ``role``; RegistryError listing what exists otherwise."""
    if role not in ROLE_INTERFACES:
        raise RegistryError(f"unknown device role {role!r}; roles: {', '.join(ROLE_INTERFACES)}")
    entry = DRIVERS.get((role, type_name))
    if entry is None:
        raise RegistryError(f"unknown {role} driver type {type_name!r}; known {role} drivers: "
                            f"{', '.join(driver_types(role)) or 'none'}")
    module_name, _, cls_name = entry.target.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as e:
        if e.name == module_name:
            raise RegistryError(f"{role} driver {type_name!r}: its module {module_name} is not part of this "
                                "installation yet") from e
        raise
    base = ROLE_INTERFACES[role]
    if cls_name:
        return getattr(module, cls_name)
    found = [c for _, c in inspect.getmembers(module, inspect.isclass)
             if issubclass(c, base) and c is not base and c.__module__ == module_name and not inspect.isabstract(c)]
    if len(found) != 1:
        raise RegistryError(f"{role} driver {type_name!r}: expected one {base.__name__} class in {module_name}, "
                            f"found {[c.__name__ for c in found]}")
    return found[0]

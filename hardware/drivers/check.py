"""Check a hardware configuration device by device (``dexmove hw check CONFIG --connect``).

Without ``connect`` each device is only constructed from its section (no vendor library is imported,
nothing is opened) and its vendor library is looked for: a valid section whose library is not installed
here is reported ``installed=False`` with the command that installs it. With ``connect`` each device is opened on its own, read once and closed, and the
result says what is wrong (library missing, no camera with that serial, silent CAN bus, ...). A device
that fails does not hide the others.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Callable
from dataclasses import dataclass
from types import ModuleType

from ..errors import DexMoveError
from ..optional import install_hint
from . import build
from .clock import WallClock
from .config import HardwareConfig
from .registry import DRIVERS


@dataclass(frozen=True)
class DeviceCheck:
    role: str
    name: str
    type_name: str
    ok: bool
    """Without ``connect``: the section is valid; with it: the device opened and was read."""
    detail: str
    installed: bool = True
    """The driver's vendor library can be imported here (looked up, not imported)."""


def library_installed(module: str | None) -> bool:
    """Whether ``module`` (a top-level package) is installed, without importing it."""
    if module is None:
        return True
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def _readers() -> dict[str, Callable]:
    return {
        "arm": lambda d: f"wrist at {d.read_state().wrist_pose.position.round(3).tolist()} m",
        "hand": lambda d: f"serial {d.serial}, joints at {d.read_state().positions_rad.round(2).tolist()} rad",
        "tactile": lambda d: f"{len(d.read().fingers)} fingers read",
        "tracker": lambda d: ", ".join(f"{n}: {'lost' if o.lost else 'seen'}" for n, o in d.read().objects.items()),
        "camera": lambda d: "frame {1}x{0}".format(*d.capture().color.shape[:2]),
    }


def check_hardware(cfg: HardwareConfig, connect: bool = False,
                   modules: dict[str, ModuleType] | None = None) -> list[DeviceCheck]:
    """One :class:`DeviceCheck` per device of ``cfg`` (see the module docstring)."""
    modules = modules or {}
    out: list[DeviceCheck] = []
    cameras: dict = {}
    plan: list[tuple[str, str, str, Callable]] = [
        ("arm", "arm", cfg.arm.type, lambda: build._arm(cfg, modules)),
        ("hand", "hand", cfg.hand.type, lambda: build._hand(cfg)),
        ("tactile", "tactile", cfg.tactile.type, lambda: build._tactile(cfg)),
    ]
    for cam in cfg.cameras:
        plan.append(("camera", cam.name, cam.type, lambda cam=cam: build._cameras(
            cfg.model_copy(update={"cameras": [cam]}), modules)[cam.name]))
    plan.append(("tracker", "tracker", cfg.tracker.type, lambda: build._tracker(cfg, cameras, WallClock())))
    readers = _readers()
    for role, name, type_name, make in plan:
        try:
            device = make()
        except (DexMoveError, KeyError) as e:
            detail = f"needs camera {e} which failed above" if isinstance(e, KeyError) else str(e)
            out.append(DeviceCheck(role, name, type_name, False, f"cannot build: {detail}"))
            continue
        if role == "camera":
            cameras[name] = device
        if not connect:
            entry = DRIVERS[(role, type_name)]
            if library_installed(entry.library):
                out.append(DeviceCheck(role, name, type_name, True, f"configured ({entry.summary})"))
            else:
                out.append(DeviceCheck(role, name, type_name, True, f"configured ({entry.summary}), but its library "
                                       f"{entry.library!r} is not installed here: {install_hint(entry.library)}",
                                       installed=False))
            continue
        try:
            device.connect()
            try:
                detail = readers[role](device)
            finally:
                device.close()
            out.append(DeviceCheck(role, name, type_name, True, detail))
        except DexMoveError as e:
            out.append(DeviceCheck(role, name, type_name, False, str(e)))
    return out

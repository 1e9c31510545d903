"""Import guard for optional libraries: the real robot's (the ``hardware`` extra), Ray (``scale``) and
pyarrow (``lerobot``, the dataset export).

Drivers import their vendor library through :func:`require` at connect time, so ``import hardware``
works on a machine without them and a missing library gives an install hint instead of a bare
``ImportError``.
"""

from __future__ import annotations

import importlib
from types import ModuleType

from .errors import DeviceError

EXTRAS: dict[str, str] = {
    "pyrealsense2": "hardware",
    "franky": "hardware",
    "ray": "scale",
    "pyarrow": "lerobot",
    "rerun": "viz",
}
"""Module -> the dexmove extra that installs it."""


class MissingDependencyError(DeviceError, ImportError):
    """An optional library needed by a driver is not installed."""


def install_hint(module: str) -> str:
    """The pip command that installs ``module``: its dexmove extra where it has one."""
    top = module.split(".")[0]
    extra = EXTRAS.get(top)
    return f"pip install 'dexmove[{extra}]'" if extra else f"pip install {top}"


def require(module: str, purpose: str) -> ModuleType:
    """Import ``module`` or raise :class:`MissingDependencyError` naming the extra that provides it."""
    try:
        return importlib.import_module(module)
    except ImportError as e:
        hint = install_hint(module)
        raise MissingDependencyError(f"{purpose} needs the Python package {module!r}, which is not installed "
                                     f"({e}); install it with: {hint}") from e


def available(module: str) -> bool:
    """Whether ``module`` can be imported (without raising)."""
    try:
        importlib.import_module(module)
    except ImportError:
        return False
    return True

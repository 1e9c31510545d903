"""Build a rig from a configuration: the one place that picks concrete devices.

Skills and tasks receive the :class:`~hardware.rig.Rig` and see only the interfaces.
"""

from __future__ import annotations

from pathlib import Path

from hardware.errors import ConfigError
from hardware.rig import Rig
from hardware.scene import Scene, load_scene, resolve_scene
from hardware.sim import SimRigSettings, build_sim_rig


def load_scene_arg(scene: str | Path | None) -> Scene:
    """A scene from a CLI/config argument: None (default), a builtin name or a file path."""
    return load_scene(resolve_scene(None if scene is None else str(scene)))


def build_rig(mode: str = "sim", settings: SimRigSettings | None = None, hardware_config: Path | None = None,
              scene: str | Path | Scene | None = None) -> Rig:
    """A rig for ``mode`` ``sim`` or ``hardware``. On hardware, ``scene`` (a scene file, builtin name or
    :class:`Scene`) describes the real table - objects, regions, people - and is attached as ``rig.scene``
    so that skills and tasks can check goals before anything moves."""
    if mode == "sim":
        return build_sim_rig(settings)[1]
    if mode == "hardware":  # the real rig from a hardware config file, behind the safety layer
        from hardware.drivers.build import (
            build_hardware_rig,  # lazy: hardware.drivers.build takes about 0.4 s to import; only this path needs it
        )
        from hardware.drivers.config import (  # lazy: hardware.drivers.config takes about 0.4 s to import; only this path needs it
            EXAMPLE_CONFIG,
            load_hardware_config,
        )

        if hardware_config is None:
            raise ConfigError(f"hardware mode needs a hardware config file (an example: {EXAMPLE_CONFIG})")
        rig = build_hardware_rig(load_hardware_config(hardware_config))
        if scene is not None:
            rig.scene = scene if isinstance(scene, Scene) else load_scene_arg(scene)
        return rig
    raise ConfigError(f"unknown rig mode {mode!r}; expected 'sim' or 'hardware'")

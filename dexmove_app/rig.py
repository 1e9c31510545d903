"""Build a rig from a configuration: the one place that picks concrete devices.

Skills and tasks receive the :class:`~hardware.rig.Rig` and see only the interfaces.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from hardware.errors import ConfigError
from hardware.rig import Rig
from hardware.scene import Scene, load_scene, resolve_scene


@dataclass(frozen=True)
class SimRigSettings:
    """Simulated (dry-run) rig: a scene (builtin name or YAML path; None = default) and sensor noise."""

    scene: str | None = None
    seed: int = 0
    cameras: bool = True
    tactile_noise_std: float = 0.0
    tracker_position_noise_m: float = 0.0
    tracker_yaw_noise_rad: float = 0.0
    tracker_dropout_prob: float = 0.0


def load_scene_arg(scene: str | Path | None) -> Scene:
    """A scene from a CLI/config argument: None (default), a builtin name or a file path."""
    return load_scene(resolve_scene(None if scene is None else str(scene)))


def build_sim_rig(settings: SimRigSettings | None = None, scene: Scene | None = None):
    """(SimWorld, Rig) for a simulated dry run."""
    from hardware.sim import SimSensorsConfig, TactileModelConfig, TrackerNoiseConfig, build_sim

    settings = settings or SimRigSettings()
    scene = scene or load_scene_arg(settings.scene)
    for field_name in ("tactile_noise_std", "tracker_position_noise_m", "tracker_yaw_noise_rad"):
        if getattr(settings, field_name) < 0:
            raise ConfigError(f"SimRigSettings.{field_name} must be >= 0, got {getattr(settings, field_name)}")
    if not 0 <= settings.tracker_dropout_prob <= 1:
        raise ConfigError(f"SimRigSettings.tracker_dropout_prob must be in [0, 1], got {settings.tracker_dropout_prob}")
    sensors = SimSensorsConfig(
        tactile=TactileModelConfig(noise_std=settings.tactile_noise_std),
        tracker=TrackerNoiseConfig(settings.tracker_position_noise_m, settings.tracker_yaw_noise_rad,
                                   settings.tracker_dropout_prob),
    )
    return build_sim(scene, sensors=sensors, seed=settings.seed, cameras=settings.cameras)


def build_rig(mode: str = "sim", settings: SimRigSettings | None = None, hardware_config: Path | None = None,
              scene: str | Path | Scene | None = None) -> Rig:
    """A rig for ``mode`` ``sim`` or ``hardware``. On hardware, ``scene`` (a scene file, builtin name or
    :class:`Scene`) describes the real table - objects, regions, people - and is attached as ``rig.scene``
    so that skills and tasks can check goals before anything moves."""
    if mode == "sim":
        return build_sim_rig(settings)[1]
    if mode == "hardware":  # the real rig from a hardware config file, behind the safety layer
        from hardware.drivers.build import build_hardware_rig
        from hardware.drivers.config import EXAMPLE_CONFIG, load_hardware_config

        if hardware_config is None:
            raise ConfigError(f"hardware mode needs a hardware config file (an example: {EXAMPLE_CONFIG})")
        rig = build_hardware_rig(load_hardware_config(hardware_config))
        if scene is not None:
            rig.scene = scene if isinstance(scene, Scene) else load_scene_arg(scene)
        return rig
    raise ConfigError(f"unknown rig mode {mode!r}; expected 'sim' or 'hardware'")

"""Assemble a simulated :class:`~hardware.rig.Rig` around a :class:`SimWorld`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError, check_choice
from ..interfaces.arm import ArmKind
from ..rig import PERCEPTIONS, SENSOR_MODELS, Perception, Rig, SensorModel
from ..scene import Scene, load_scene, resolve_scene
from .camera_noise import CameraNoiseConfig
from .config import WorldConfig
from .devices import (
    SimArm,
    SimClock,
    SimDepthCamera,
    SimHand,
    SimObjectTracker,
    SimSensorsConfig,
    SimTactileSensor,
    TrackerNoiseConfig,
)
from .render import SharedRenderer
from .tactile_model import TactileModelConfig
from .tracker_model import TRACKER_MODELS, TrackerModel
from .world import SimWorld


@dataclass(frozen=True)
class SimRigSettings:
    """Simulated (dry-run) rig: a scene (builtin name or YAML path; None = default) and sensor noise."""

    scene: str | None = None
    seed: int = 0
    perception: Perception = "camera"
    """Where the skill's object clouds come from (:data:`hardware.rig.Perception`)."""
    cameras: bool | None = None
    """Depth cameras on the rig; None: as ``perception`` needs them (``model`` runs without, which is faster;
    True there keeps them for snapshots and videos only)."""
    tactile_noise_std: float = 0.0
    tracker_position_noise_m: float = 0.0
    tracker_yaw_noise_rad: float = 0.0
    tracker_dropout_prob: float = 0.0
    sensors: SensorModel = "realistic"
    """The depth cameras' errors (:data:`SensorModel`), and the tracker's unless ``tracker`` is given."""
    tracker: TrackerModel | None = None
    """How the object tracker measures (:data:`~.tracker_model.TrackerModel`); None: :func:`tracker_model_for`
    the sensors (ArUco markers with realistic sensors, the exact state with ideal ones)."""
    arm: ArmKind = "floating"
    """What carries the hand (see :data:`hardware.sim.config.ArmKind`)."""


def tracker_model_for(sensors: SensorModel, tracker: TrackerModel | None = None, where: str = "") -> TrackerModel:
    """The tracker model a simulated rig runs: ``tracker`` when given, else ``aruco`` with realistic sensors
    and ``exact`` with ideal ones. ConfigError on an unknown choice, its field named with ``where`` in front
    (e.g. ``"SimRigSettings."``)."""
    if tracker is not None:
        check_choice(tracker, TRACKER_MODELS, f"{where}tracker")
        return tracker
    check_choice(sensors, SENSOR_MODELS, f"{where}sensors")
    return "aruco" if sensors == "realistic" else "exact"


def make_sim_rig(world: SimWorld, sensors: SimSensorsConfig | None = None, cameras: bool = True,
                 perception: Perception = "camera") -> Rig:
    """All five roles on one world. Sensor noise streams are seeded from the world's seed."""
    if perception == "camera" and not cameras:
        raise ConfigError("camera perception needs the depth cameras: build the rig with cameras, or with "
                          "perception 'model'")
    sensors = sensors or SimSensorsConfig()
    seed = world.seed
    return Rig(
        arm=SimArm(world),
        hand=SimHand(world),
        tactile=SimTactileSensor(world, sensors.tactile, rng=np.random.default_rng([seed, 1])),
        tracker=SimObjectTracker(world, sensors.tracker, rng=np.random.default_rng([seed, 2])),
        clock=SimClock(world),
        cameras=sim_cameras(world, sensors.camera) if cameras else {},
        mode="sim",
        scene=world.scene,
        perception=perception,
    )


def sim_cameras(world: SimWorld, noise: CameraNoiseConfig) -> dict[str, SimDepthCamera]:
    """The world's depth cameras with ``noise`` (each its own stream, seeded by the world's seed and its
    camera id); those of one resolution share one renderer (one GL context)."""
    shared: dict[tuple[int, int], SharedRenderer] = {}
    out = {}
    for name in world.camera_names:
        w, h = (int(v) for v in world.model.cam_resolution[world.model.camera(name).id])
        out[name] = SimDepthCamera(world, name, renderer=shared.setdefault((h, w), SharedRenderer(world.model, h, w)),
                                   noise=noise)
    return out


def build_sim(scene: Scene, config: WorldConfig | None = None, sensors: SimSensorsConfig | None = None,
              seed: int = 0, cameras: bool = True, perception: Perception | None = None) -> tuple[SimWorld, Rig]:
    """World and rig in one call; ``perception`` None: by camera where the rig has cameras, else the model."""
    world = SimWorld(scene, config, seed)
    return world, make_sim_rig(world, sensors, cameras, perception or ("camera" if cameras else "model"))


def build_sim_rig(settings: SimRigSettings | None = None, scene: Scene | None = None) -> tuple[SimWorld, Rig]:
    """(SimWorld, Rig) for a simulated dry run: ``scene``, else the settings' scene (builtin name or path)."""
    settings = settings or SimRigSettings()
    scene = scene or load_scene(resolve_scene(settings.scene))
    for field_name in ("tactile_noise_std", "tracker_position_noise_m", "tracker_yaw_noise_rad"):
        if getattr(settings, field_name) < 0:
            raise ConfigError(f"SimRigSettings.{field_name} must be >= 0, got {getattr(settings, field_name)}")
    if not 0 <= settings.tracker_dropout_prob <= 1:
        raise ConfigError(f"SimRigSettings.tracker_dropout_prob must be in [0, 1], got {settings.tracker_dropout_prob}")
    check_choice(settings.sensors, SENSOR_MODELS, "SimRigSettings.sensors")
    sensors = SimSensorsConfig(
        tactile=TactileModelConfig(noise_std=settings.tactile_noise_std),
        tracker=TrackerNoiseConfig(settings.tracker_position_noise_m, settings.tracker_yaw_noise_rad,
                                   settings.tracker_dropout_prob,
                                   model=tracker_model_for(settings.sensors, settings.tracker, "SimRigSettings.")),
        camera=CameraNoiseConfig() if settings.sensors == "realistic" else CameraNoiseConfig.ideal(),
    )
    check_choice(settings.perception, PERCEPTIONS, "SimRigSettings.perception")
    cameras = settings.perception == "camera" if settings.cameras is None else settings.cameras
    return build_sim(scene, WorldConfig(arm=settings.arm), sensors=sensors, seed=settings.seed,
                     cameras=cameras, perception=settings.perception)

"""Build the real rig from a :class:`~hardware.drivers.config.HardwareConfig`.

Each role's ``type`` is looked up in :mod:`hardware.drivers.registry`; the section's settings become the
driver's config; the rig is wrapped by the safety layer (:func:`hardware.safety.make_safe_rig`, its
monitor polling in a thread while connected). Nothing connects here: call ``rig.connect()`` (or use
``with rig:``).

``modules`` hands stand-in vendor libraries to the drivers (``{"franky": ..., "pyrealsense2": ...}``),
for dry checks of a configuration without the robot.
"""

from __future__ import annotations

import inspect
from pathlib import Path
from types import ModuleType

import numpy as np

from .. import allegro, estop
from ..errors import ConfigError
from ..interfaces.arm import ArmLimits, WorkspaceBounds
from ..rig import Rig
from ..safety import SafeRig, SafetyConfig, make_safe_rig
from ..scene.yamlio import YamlFileError, path_is, read_yaml_file
from .allegro_can import AllegroCanConfig
from .aruco import ArucoTrackerConfig, MarkerSpec
from .clock import WallClock
from .config import HardwareConfig, read_pose_file
from .franka import FrankaConfig
from .limits import MAX_ZERO_OFFSET_DEG
from .realsense import RealSenseConfig
from .registry import resolve_driver

__all__ = ["build_hardware_rig", "safety_config", "read_zero_offsets"]


def safety_config(cfg: HardwareConfig) -> SafetyConfig:
    s = cfg.safety
    return SafetyConfig(
        workspace=WorkspaceBounds(tuple(s.workspace_lower_m), tuple(s.workspace_upper_m)),
        max_wrist_speed_m_s=s.max_wrist_speed_m_s,
        max_wrist_angular_speed_rad_s=float(np.radians(s.max_wrist_angular_speed_deg_s)),
        max_joint_speed_rad_s=float(np.radians(s.max_joint_speed_deg_s)),
        mode=s.mode,
        stale_after_s=s.stale_after_ms / 1000.0,
        estop_file=cfg.resolve(s.estop_file) if s.estop_file is not None else None,
        machine_estop_file=estop.MACHINE_ESTOP_FILE,  # `hw stop` sets it when the rig's own latch fails
    )


def read_zero_offsets(path: str | Path) -> np.ndarray:
    """(16,) rad from a ``zero_offsets_deg`` YAML (written by :mod:`hardware.calibration.hand_zero`); each offset
    finite and within +-30 deg (:data:`~hardware.drivers.limits.MAX_ZERO_OFFSET_DEG`)."""
    path = Path(path)
    if not path_is(path, "any"):
        raise ConfigError(f"{path}: zero-offset file not found (run `hardware.calibration.hand_zero`)")
    doc = read_yaml_file(path, YamlFileError, "zero-offset file")
    doc.refuse_duplicates(YamlFileError)
    values = doc.data.get("zero_offsets_deg") if isinstance(doc.data, dict) else None
    if not isinstance(values, list) or len(values) != allegro.NUM_JOINTS:
        raise ConfigError(f"{path}: expected a mapping with zero_offsets_deg: [{allegro.NUM_JOINTS} numbers], got "
                          f"{values!r}"[:300])
    bad = [(i, v) for i, v in enumerate(values) if isinstance(v, bool) or not isinstance(v, int | float)
           or not abs(v) <= MAX_ZERO_OFFSET_DEG]
    if bad:
        i, v = bad[0]
        raise ConfigError(f"{path}: zero_offsets_deg[{i}] ({allegro.JOINT_NAMES[i]}) must be a number in "
                          f"-{MAX_ZERO_OFFSET_DEG:g} .. {MAX_ZERO_OFFSET_DEG:g} deg, got {v!r}"
                          + (f" (and {len(bad) - 1} more)" if len(bad) > 1 else ""))
    return np.radians(np.asarray(values, float))


def _hand(cfg: HardwareConfig):
    h = cfg.hand
    if h.zero_offsets_file is not None:
        offsets = read_zero_offsets(cfg.resolve(h.zero_offsets_file))
    else:
        offsets = np.radians(h.zero_offsets_deg) if h.zero_offsets_deg is not None else np.zeros(16)
    gains = {k: tuple(float(x) for x in getattr(h, k)) for k in ("kp_pwm_per_rad", "kd_pwm_s_per_rad")
             if getattr(h, k) is not None}
    c = AllegroCanConfig(interface=h.interface, channel=h.channel, bitrate=h.bitrate, device_id=h.device_id,
                         period_ms=h.period_ms, zero_offsets_rad=tuple(float(v) for v in offsets),
                         max_temperature_c=h.max_temperature_c, **gains)
    return resolve_driver("hand", h.type)(c, name="allegro")


def _arm(cfg: HardwareConfig, modules: dict[str, ModuleType]):
    a, s = cfg.arm, safety_config(cfg)
    c = FrankaConfig(address=a.address, relative_dynamics_factor=a.relative_dynamics_factor,
                     base_in_table=a.base_in_table.to_pose(), wrist_in_flange=a.wrist_in_flange.to_pose(),
                     workspace=s.workspace, limits=ArmLimits(s.max_wrist_speed_m_s, s.max_wrist_angular_speed_rad_s))
    return resolve_driver("arm", a.type)(c, name="franka", module=modules.get("franky"))


def _cameras(cfg: HardwareConfig, modules: dict[str, ModuleType]) -> dict:
    out = {}
    for cam in cfg.cameras:
        pose = cam.extrinsics.to_pose() if cam.extrinsics is not None else \
            read_pose_file(cfg.resolve(cam.extrinsics_file), "T_table_camera")
        c = RealSenseConfig(cam.serial, cam.width, cam.height, cam.fps, camera_pose=pose)
        out[cam.name] = resolve_driver("camera", cam.type)(c, name=cam.name, module=modules.get("pyrealsense2"))
    return out


def _tactile(cfg: HardwareConfig):
    """The tactile driver: ``from_hardware_config(options, base_dir)`` if its module has it, else ``cls(**options)``."""
    cls = resolve_driver("tactile", cfg.tactile.type)
    module = inspect.getmodule(cls)
    factory = getattr(module, "from_hardware_config", None)
    if factory is not None:
        return factory(dict(cfg.tactile.options), cfg.resolve(Path(".")))
    try:
        return cls(**cfg.tactile.options)
    except TypeError as e:
        raise ConfigError(f"tactile.options do not fit {cls.__name__}: {e}") from None


def _tracker(cfg: HardwareConfig, cameras: dict, clock):
    t = cfg.tracker
    objects = {o.name: tuple(MarkerSpec(m.id, m.size_m, m.pose_in_object.to_pose()) for m in o.markers)
               for o in t.objects}
    heights = {o.name: o.rest_height_m for o in t.objects if o.rest_height_m is not None}
    c = ArucoTrackerConfig(objects, dictionary=t.dictionary, planar=t.planar, rest_heights_m=heights)
    return resolve_driver("tracker", t.type)([cameras[n] for n in t.cameras], c, name="aruco", clock=clock)


def build_hardware_rig(cfg: HardwareConfig, modules: dict[str, ModuleType] | None = None) -> SafeRig:
    """The real rig for ``cfg``, wrapped by the safety layer (not connected yet)."""
    modules = modules or {}
    clock = WallClock()
    cameras = _cameras(cfg, modules)
    raw = Rig(arm=_arm(cfg, modules), hand=_hand(cfg), tactile=_tactile(cfg), tracker=_tracker(cfg, cameras, clock),
              clock=clock, cameras=cameras, mode="hardware")
    return make_safe_rig(raw, safety_config(cfg), realtime=True)

"""The hardware configuration file (YAML): which driver runs each role, and its settings.

Validated with pydantic like scene files; every problem names the file, the YAML line, the field and
what is expected (:class:`HardwareConfigError`). Units are in the key names; angles in this file are
degrees (``rpy_deg``: roll, pitch, yaw about the fixed x, y, z axes) and are converted to radians once,
here. Relative paths (extrinsics, zero offsets, the e-stop latch) start at the file's folder.
An annotated example: ``hardware/drivers/data/example_rig.yaml``.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from .. import allegro
from ..errors import ConfigError
from ..geometry import Pose3D, mat_to_quat
from ..interfaces.arm import WorkspaceBounds
from ..scene.checks import raise_problems
from ..scene.diagnostics import duplicate_key_problems, problems_from_validation_error
from ..scene.loader import parse_yaml
from .aruco import aruco_dictionaries

__all__ = ["HardwareConfig", "HardwareConfigError", "Transform", "load_hardware_config", "load_hardware_config_text",
           "read_pose_file", "write_pose_file", "EXAMPLE_CONFIG"]

EXAMPLE_CONFIG = Path(__file__).resolve().parent / "data" / "example_rig.yaml"

Vec3 = tuple[float, float, float]
DEFAULT_ESTOP_FILE = Path(tempfile.gettempdir()) / "dexmove-estop.json"


class HardwareConfigError(ConfigError):
    """An invalid hardware configuration file; ``problems`` has one line per problem (file:line: field: ...)."""

    def __init__(self, path: str, problems: list[str]):
        self.path, self.problems = path, list(problems)
        super().__init__("\n  - ".join([f"invalid hardware config {path}: {len(self.problems)} problem(s)",
                                        *self.problems]))


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def rpy_to_quat(rpy_rad: np.ndarray) -> np.ndarray:
    r, p, y = rpy_rad
    cx, sx, cy, sy, cz, sz = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return mat_to_quat(Rz @ Ry @ Rx)


class Transform(_Model):
    """A rigid transform: ``position_m`` and either ``rpy_deg`` or ``quat_wxyz``."""

    position_m: Vec3 = (0.0, 0.0, 0.0)
    rpy_deg: Vec3 | None = Field(None, description="roll, pitch, yaw (deg) about the fixed x, y, z axes")
    quat_wxyz: tuple[float, float, float, float] | None = Field(None, description="unit quaternion (w, x, y, z)")

    @model_validator(mode="after")
    def _one_rotation(self) -> Transform:
        if self.rpy_deg is not None and self.quat_wxyz is not None:
            raise_problems([(("quat_wxyz",), "give either rpy_deg or quat_wxyz, not both")])
        if self.quat_wxyz is not None and not 0.5 < float(np.linalg.norm(self.quat_wxyz)) < 1.5:
            raise_problems([(("quat_wxyz",), f"must be a unit quaternion (got norm "
                                             f"{float(np.linalg.norm(self.quat_wxyz)):.3f})")])
        return self

    def to_pose(self) -> Pose3D:
        if self.quat_wxyz is not None:
            return Pose3D(np.array(self.position_m), np.array(self.quat_wxyz))
        return Pose3D(np.array(self.position_m), rpy_to_quat(np.radians(self.rpy_deg or (0.0, 0.0, 0.0))))


class SafetySection(_Model):
    mode: Literal["clamp", "refuse"] = "clamp"
    workspace_lower_m: Vec3 = WorkspaceBounds().lower_m
    workspace_upper_m: Vec3 = WorkspaceBounds().upper_m
    max_wrist_speed_m_s: Annotated[float, Field(gt=0, le=1.0)] = 0.25
    max_wrist_angular_speed_deg_s: Annotated[float, Field(gt=0, le=180)] = 86.0
    max_joint_speed_deg_s: Annotated[float, Field(gt=0, le=401)] = 400.0
    stale_after_ms: Annotated[float, Field(gt=0, le=1000)] = 100.0
    estop_file: Path | None = Field(DEFAULT_ESTOP_FILE, description="latch file `dexmove hw stop` writes")

    @model_validator(mode="after")
    def _box(self) -> SafetySection:
        bad = [(("workspace_upper_m", i), f"must be above workspace_lower_m[{i}] = {lo}")
               for i, (lo, hi) in enumerate(zip(self.workspace_lower_m, self.workspace_upper_m, strict=True)) if hi <= lo]
        if bad:
            raise_problems(bad)
        return self


class FrankaSection(_Model):
    type: Literal["franka_fr3"]
    address: str = Field(description="the robot's FCI hostname or IP")
    relative_dynamics_factor: Annotated[float, Field(gt=0, le=1)] = 0.1
    base_in_table: Transform = Transform()
    wrist_in_flange: Transform = Transform()


class AllegroSection(_Model):
    type: Literal["allegro_v4_can"]
    interface: Literal["socketcan", "pcan", "kvaser", "slcan", "virtual", "udp_multicast"] = "socketcan"
    channel: str = "can0"
    bitrate: Literal[1_000_000] = 1_000_000
    device_id: Annotated[int, Field(ge=0, le=3)] = 0
    period_ms: Annotated[int, Field(ge=1, le=100)] = 3
    zero_offsets_deg: tuple[float, ...] | None = Field(None, description="16 encoder offsets (deg)")
    zero_offsets_file: Path | None = Field(None, description="YAML written by `hardware.calibration.hand_zero`")
    max_temperature_c: Annotated[float, Field(gt=0, le=100)] = 65.0
    kp_pwm_per_rad: tuple[float, ...] | None = Field(None, description="16 PD gains (PWM counts/rad); default 4000")
    kd_pwm_s_per_rad: tuple[float, ...] | None = Field(None, description="16 PD gains (PWM counts s/rad); "
                                                                         "default the stock 150-300")

    @model_validator(mode="after")
    def _offsets(self) -> AllegroSection:
        for name in ("kp_pwm_per_rad", "kd_pwm_s_per_rad"):
            v = getattr(self, name)
            if v is not None and (len(v) != allegro.NUM_JOINTS or min(v) < 0):
                raise_problems([((name,), f"expected {allegro.NUM_JOINTS} values >= 0, got {len(v)}: {list(v)}")])
        if self.zero_offsets_deg is not None and len(self.zero_offsets_deg) != allegro.NUM_JOINTS:
            raise_problems([(("zero_offsets_deg",), f"expected {allegro.NUM_JOINTS} values, got "
                                                    f"{len(self.zero_offsets_deg)}")])
        if self.zero_offsets_deg is not None and self.zero_offsets_file is not None:
            raise_problems([(("zero_offsets_file",), "give either zero_offsets_deg or zero_offsets_file, not both")])
        return self


class RealSenseSection(_Model):
    name: str = Field(min_length=1)
    type: Literal["realsense"]
    serial: str = Field(min_length=1, description="the camera's serial number (rs-enumerate-devices)")
    width: Literal[424, 480, 640, 848, 1280] = 640
    height: Literal[240, 270, 360, 480, 720] = 480
    fps: Literal[6, 15, 30, 60, 90] = 30
    extrinsics: Transform | None = Field(None, description="T_table_camera, OpenCV optical frame")
    extrinsics_file: Path | None = Field(None, description="YAML written by `hardware.calibration.charuco`")

    @model_validator(mode="after")
    def _one_source(self) -> RealSenseSection:
        if (self.extrinsics is None) == (self.extrinsics_file is None):
            raise_problems([(("extrinsics",), "give exactly one of extrinsics or extrinsics_file (the camera pose in "
                                              "the table frame)")])
        return self


class TactileSection(_Model):
    type: Literal["tactile_usb"]
    options: dict[str, Any] = Field(default_factory=dict, description="passed to the tactile driver")


class ArucoMarker(_Model):
    id: Annotated[int, Field(ge=0)]
    size_m: Annotated[float, Field(gt=0, le=0.5)]
    pose_in_object: Transform = Transform()


class ArucoObject(_Model):
    name: str = Field(min_length=1)
    rest_height_m: Annotated[float, Field(ge=0)] | None = None
    markers: list[ArucoMarker] = Field(min_length=1)


class ArucoSection(_Model):
    type: Literal["aruco"]
    cameras: list[str] = Field(min_length=1)
    dictionary: str = "DICT_4X4_50"
    planar: bool = True
    objects: list[ArucoObject] = Field(min_length=1)

    @model_validator(mode="after")
    def _ids(self) -> ArucoSection:

        problems = []
        if self.dictionary not in aruco_dictionaries():
            problems.append((("dictionary",), f"unknown ArUco dictionary {self.dictionary!r}; known: "
                                              f"{', '.join(aruco_dictionaries())}"))
        seen: dict[int, str] = {}
        for i, obj in enumerate(self.objects):
            for j, m in enumerate(obj.markers):
                if m.id in seen:
                    problems.append((("objects", i, "markers", j, "id"), f"marker id {m.id} is already used by "
                                                                         f"{seen[m.id]!r}; ids must be unique"))
                seen.setdefault(m.id, obj.name)
        if problems:
            raise_problems(problems)
        return self


class HardwareConfig(_Model):
    """The whole rig: one driver per role, the cameras, and the safety limits."""

    name: str = Field(min_length=1)
    arm: FrankaSection
    hand: AllegroSection
    tactile: TactileSection
    tracker: ArucoSection
    cameras: list[RealSenseSection] = Field(default_factory=list)
    safety: SafetySection = SafetySection()

    @model_validator(mode="after")
    def _cross(self) -> HardwareConfig:
        problems = []
        names: dict[str, int] = {}
        serials: dict[str, int] = {}
        for i, cam in enumerate(self.cameras):
            if cam.name in names:
                problems.append((("cameras", i, "name"), f"camera name {cam.name!r} is also cameras[{names[cam.name]}]"))
            if cam.serial in serials:
                problems.append((("cameras", i, "serial"), f"serial {cam.serial!r} is also cameras[{serials[cam.serial]}]"))
            names.setdefault(cam.name, i)
            serials.setdefault(cam.serial, i)
        for i, c in enumerate(self.tracker.cameras):
            if c not in names:
                problems.append((("tracker", "cameras", i), f"no camera named {c!r}; cameras: {', '.join(names) or 'none'}"))
        if problems:
            raise_problems(problems)
        return self

    # resolved by the loader: the folder relative paths start from
    _base_dir: Path = Path(".")

    def resolve(self, p: Path) -> Path:
        return p if p.is_absolute() else (self._base_dir / p)


def load_hardware_config_text(text: str, source: str = "<string>", base_dir: Path | None = None) -> HardwareConfig:
    """Parse and validate hardware-config YAML ``text``; relative paths start at ``base_dir`` (default cwd)."""
    node, data = parse_yaml(text, source, HardwareConfigError)
    if not isinstance(data, dict):
        raise HardwareConfigError(source, [f"{source}:1: <top level>: expected a mapping with keys "
                                           f"{', '.join(HardwareConfig.model_fields)}"])
    problems = duplicate_key_problems(node, data, source)
    try:
        cfg = HardwareConfig.model_validate(data)
    except ValidationError as exc:
        raise HardwareConfigError(source, problems + problems_from_validation_error(exc, HardwareConfig, data, node,
                                                                                    source)) from None
    if problems:
        raise HardwareConfigError(source, problems)
    cfg._base_dir = Path(base_dir) if base_dir is not None else Path.cwd()
    return cfg


def load_hardware_config(path: str | Path) -> HardwareConfig:
    """Load and validate the hardware configuration file at ``path``."""
    path = Path(path).expanduser()
    if not path.is_file():
        raise HardwareConfigError(str(path), [f"{path}: file not found (looked for {path.resolve()}); an example is "
                                              f"{EXAMPLE_CONFIG}"])
    return load_hardware_config_text(path.read_text(encoding="utf-8"), str(path), path.resolve().parent)


# ---------------------------------------------------------------------- pose files (calibration results)
def write_pose_file(path: str | Path, key: str, pose: Pose3D, **info: Any) -> Path:
    """Write ``{key: {position_m, quat_wxyz}, **info}`` as YAML (used for camera extrinsics)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    body = {key: {"position_m": [float(v) for v in pose.position], "quat_wxyz": [float(v) for v in pose.quat]}}
    body.update({k: (float(v) if isinstance(v, np.floating) else v) for k, v in info.items()})
    path.write_text(yaml.safe_dump(body, sort_keys=False))
    return path


def read_pose_file(path: str | Path, key: str) -> Pose3D:
    """The pose stored under ``key`` by :func:`write_pose_file`; ConfigError naming the file otherwise."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
        return Transform.model_validate(data[key]).to_pose()
    except FileNotFoundError:
        raise ConfigError(f"{path}: pose file not found (run the calibration that writes it)") from None
    except (KeyError, TypeError, ValidationError, yaml.YAMLError) as e:
        raise ConfigError(f"{path}: expected a mapping {key}: {{position_m: [x, y, z], quat_wxyz: [w, x, y, z]}} "
                          f"({type(e).__name__}: {e})") from None

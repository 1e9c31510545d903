"""The hardware configuration file (YAML): which driver runs each role, and its settings.

Validated with pydantic like scene files; every problem names the file, the YAML line, the field and
what is expected (:class:`HardwareConfigError`). Units are in the key names; angles in this file are
degrees (``rpy_deg``: roll, pitch, yaw about the fixed x, y, z axes) and are converted to radians once,
here. Relative paths (extrinsics, zero offsets, the e-stop latch) start at the file's folder.
An annotated example: ``hardware/drivers/data/example_rig.yaml``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from .. import allegro
from ..errors import ConfigError
from ..estop import MACHINE_ESTOP_FILE
from ..geometry import Pose3D, mat_to_quat
from ..interfaces.arm import WorkspaceBounds
from ..scene.checks import raise_problems
from ..scene.diagnostics import duplicate_key_problems, problems_from_validation_error
from ..scene.yamlio import parse_yaml_text, path_is, read_text_file, read_yaml_file, safe_resolve
from .aruco import aruco_dictionaries, dictionary_size
from .limits import (
    MAX_BASE_DISTANCE_M,
    MAX_CAMERA_DISTANCE_M,
    MAX_KD_PWM_S_PER_RAD,
    MAX_KP_PWM_PER_RAD,
    MAX_MARKER_OFFSET_M,
    MAX_MOUNT_OFFSET_M,
    MAX_REST_HEIGHT_M,
    MAX_RPY_DEG,
    MAX_ZERO_OFFSET_DEG,
    MIN_WORKSPACE_Z_M,
    workspace_reach_problem,
)

__all__ = ["HardwareConfig", "HardwareConfigError", "Transform", "load_hardware_config", "load_hardware_config_text",
           "read_pose_file", "write_pose_file", "EXAMPLE_CONFIG"]

EXAMPLE_CONFIG = Path(__file__).resolve().parent / "data" / "example_rig.yaml"

Num = Annotated[float, Field(strict=True, allow_inf_nan=False)]
"""A finite number: ``true``, ``"0.6"`` and ``.inf`` are refused (strict: no text or booleans as numbers)."""
Int = Annotated[int, Field(strict=True)]
Bool = Annotated[bool, Field(strict=True)]
Text = Annotated[str, Field(strict=True, min_length=1, max_length=256, pattern=r"\S")]
"""Non-empty text with at least one non-blank character."""
Word = Annotated[str, Field(strict=True, min_length=1, max_length=128, pattern=r"^\S+$")]
"""Non-empty text without blanks (addresses, channels)."""
Vec3 = tuple[Num, Num, Num]
Angles = tuple[Num, Num, Num]
DEFAULT_ESTOP_FILE = MACHINE_ESTOP_FILE


class HardwareConfigError(ConfigError):
    """An invalid hardware configuration file; ``problems`` has one line per problem (file:line: field: ...)."""

    def __init__(self, path: str, problems: list[str]):
        self.path, self.problems = path, list(problems)
        super().__init__("\n  - ".join([f"invalid hardware config {path}: {len(self.problems)} problem(s)",
                                        *self.problems]))

    def __reduce__(self):  # rebuilt from its own arguments when it crosses a process boundary
        return (type(self), (self.path, self.problems))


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
    """A rigid transform: ``position_m`` and either ``rpy_deg`` (each within +-360) or ``quat_wxyz``."""

    position_m: Vec3 = (0.0, 0.0, 0.0)
    rpy_deg: Angles | None = Field(None, description="roll, pitch, yaw (deg) about the fixed x, y, z axes")
    quat_wxyz: tuple[Num, Num, Num, Num] | None = Field(None, description="unit quaternion (w, x, y, z)")

    @model_validator(mode="after")
    def _one_rotation(self) -> Transform:
        if self.rpy_deg is not None and self.quat_wxyz is not None:
            raise_problems([(("quat_wxyz",), "give either rpy_deg or quat_wxyz, not both")])
        if self.quat_wxyz is not None and not 0.5 < math.hypot(*self.quat_wxyz) < 1.5:
            raise_problems([(("quat_wxyz",), f"must be a unit quaternion (got norm "
                                             f"{math.hypot(*self.quat_wxyz):.3g})")])
        bad = [(("rpy_deg", i), f"must be in -{MAX_RPY_DEG:g} .. {MAX_RPY_DEG:g} deg (got {a:g})")
               for i, a in enumerate(self.rpy_deg or ()) if abs(a) > MAX_RPY_DEG]
        if bad:
            raise_problems(bad)
        return self

    def to_pose(self) -> Pose3D:
        if self.quat_wxyz is not None:
            return Pose3D(np.array(self.position_m), np.array(self.quat_wxyz))
        return Pose3D(np.array(self.position_m), rpy_to_quat(np.radians(self.rpy_deg or (0.0, 0.0, 0.0))))


def _far(t: Transform | None, loc: tuple, max_m: float, what: str) -> list[tuple[tuple, str]]:
    """A problem when ``t``'s position is farther than ``max_m`` from its parent frame's origin."""
    if t is None:
        return []
    d = math.hypot(*t.position_m)  # no overflow warning for 1e308
    if d > max_m:
        return [((*loc, "position_m"), f"{what} is {d:.3g} m from its frame's origin; at most {max_m:g} m is "
                                       "physically sensible (hardware/drivers/limits.py)")]
    return []


class SafetySection(_Model):
    mode: Literal["clamp", "refuse"] = "clamp"
    workspace_lower_m: Vec3 = Field(WorkspaceBounds().lower_m, description="table frame, m; z >= -0.1")
    workspace_upper_m: Vec3 = Field(WorkspaceBounds().upper_m, description="table frame, m; every corner of the "
                                    "box within 1.4 m of the arm's joint-2 axis")
    max_wrist_speed_m_s: Annotated[Num, Field(gt=0, le=1.0)] = 0.25
    max_wrist_angular_speed_deg_s: Annotated[Num, Field(gt=0, le=180)] = 86.0
    max_joint_speed_deg_s: Annotated[Num, Field(gt=0, le=401)] = 400.0
    stale_after_ms: Annotated[Num, Field(gt=0, le=1000)] = 100.0
    estop_file: Path | None = Field(DEFAULT_ESTOP_FILE, description="latch file `dexmove hw stop` writes")

    @model_validator(mode="after")
    def _box(self) -> SafetySection:
        bad = [(("workspace_upper_m", i), f"must be above workspace_lower_m[{i}] = {lo}")
               for i, (lo, hi) in enumerate(zip(self.workspace_lower_m, self.workspace_upper_m, strict=True)) if hi <= lo]
        if self.workspace_lower_m[2] < MIN_WORKSPACE_Z_M:
            bad.append((("workspace_lower_m", 2), f"must be >= {MIN_WORKSPACE_Z_M} m: the wrist cannot go below the "
                                                  f"table top (got {self.workspace_lower_m[2]:g})"))
        if self.estop_file is not None and not str(self.estop_file).strip(". /"):
            bad.append((("estop_file",), f"must name a file (got {str(self.estop_file)!r}); null: no latch file"))
        if bad:
            raise_problems(bad)
        return self


class FrankaSection(_Model):
    type: Literal["franka_fr3"]
    address: Word = Field(description="the robot's FCI hostname or IP")
    relative_dynamics_factor: Annotated[Num, Field(gt=0, le=1)] = 0.1
    base_in_table: Transform = Field(Transform(), description="T_table_base; within 3 m of the table centre")
    wrist_in_flange: Transform = Field(Transform(), description="the hand's flange in franky's EE frame; <= 0.3 m")

    @model_validator(mode="after")
    def _mounts(self) -> FrankaSection:
        bad = _far(self.base_in_table, ("base_in_table",), MAX_BASE_DISTANCE_M, "the arm's base") + \
            _far(self.wrist_in_flange, ("wrist_in_flange",), MAX_MOUNT_OFFSET_M, "the wrist")
        if bad:
            raise_problems(bad)
        return self


class AllegroSection(_Model):
    type: Literal["allegro_v4_can"]
    interface: Literal["socketcan", "pcan", "kvaser", "slcan", "virtual", "udp_multicast"] = "socketcan"
    channel: Word = Field("can0", description="the CAN channel (can0, PCAN_USBBUS1, ...)")
    bitrate: Literal[1_000_000] = 1_000_000
    device_id: Annotated[Int, Field(ge=0, le=3)] = 0
    period_ms: Annotated[Int, Field(ge=1, le=100)] = 3
    zero_offsets_deg: tuple[Num, ...] | None = Field(None, description="16 encoder offsets (deg), each within +-30")
    zero_offsets_file: Path | None = Field(None, description="YAML written by `hardware.calibration.hand_zero`")
    max_temperature_c: Annotated[Num, Field(gt=0, le=100)] = 65.0
    kp_pwm_per_rad: tuple[Num, ...] | None = Field(None, description="16 PD gains (PWM counts/rad), 0 .. 10000; "
                                                                     "default 4000")
    kd_pwm_s_per_rad: tuple[Num, ...] | None = Field(None, description="16 PD gains (PWM counts s/rad), 0 .. 1000; "
                                                                       "default the stock 150-300")

    @model_validator(mode="after")
    def _offsets(self) -> AllegroSection:
        for name, hi in (("kp_pwm_per_rad", MAX_KP_PWM_PER_RAD), ("kd_pwm_s_per_rad", MAX_KD_PWM_S_PER_RAD)):
            v = getattr(self, name)
            if v is not None and len(v) != allegro.NUM_JOINTS:
                raise_problems([((name,), f"expected {allegro.NUM_JOINTS} values in 0 .. {hi:g}, got {len(v)}: "
                                          f"{list(v)}")])
            out = [((name, i), f"must be in 0 .. {hi:g}, the Allegro driver's range (got {g:g})")
                   for i, g in enumerate(v or ()) if not 0 <= g <= hi]
            if out:
                raise_problems(out)
        if self.zero_offsets_deg is not None and len(self.zero_offsets_deg) != allegro.NUM_JOINTS:
            raise_problems([(("zero_offsets_deg",), f"expected {allegro.NUM_JOINTS} values, got "
                                                    f"{len(self.zero_offsets_deg)}")])
        out = [(("zero_offsets_deg", i), f"must be in -{MAX_ZERO_OFFSET_DEG:g} .. {MAX_ZERO_OFFSET_DEG:g} deg: a zero "
                                         f"offset corrects a small misalignment (got {v:g})")
               for i, v in enumerate(self.zero_offsets_deg or ()) if abs(v) > MAX_ZERO_OFFSET_DEG]
        if out:
            raise_problems(out)
        if self.zero_offsets_deg is not None and self.zero_offsets_file is not None:
            raise_problems([(("zero_offsets_file",), "give either zero_offsets_deg or zero_offsets_file, not both")])
        return self


class RealSenseSection(_Model):
    name: Text
    type: Literal["realsense"]
    serial: Word = Field(description="the camera's serial number (rs-enumerate-devices), quoted")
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
        bad = _far(self.extrinsics, ("extrinsics",), MAX_CAMERA_DISTANCE_M, "the camera")
        if bad:
            raise_problems(bad)
        return self


class TactileSection(_Model):
    type: Literal["tactile_usb"]
    options: dict[str, Any] = Field(default_factory=dict, description="passed to the tactile driver")


class ArucoMarker(_Model):
    id: Annotated[Int, Field(ge=0)]
    size_m: Annotated[Num, Field(gt=0, le=0.5)]
    pose_in_object: Transform = Field(Transform(), description="T_object_marker; within 1 m of the object's origin")

    @model_validator(mode="after")
    def _on_the_object(self) -> ArucoMarker:
        bad = _far(self.pose_in_object, ("pose_in_object",), MAX_MARKER_OFFSET_M, "the marker")
        if bad:
            raise_problems(bad)
        return self


class ArucoObject(_Model):
    name: Text
    rest_height_m: Annotated[Num, Field(ge=0, le=MAX_REST_HEIGHT_M)] | None = None
    markers: list[ArucoMarker] = Field(min_length=1)


class ArucoSection(_Model):
    type: Literal["aruco"]
    cameras: list[Text] = Field(min_length=1)
    dictionary: Word = "DICT_4X4_50"
    planar: Bool = True
    objects: list[ArucoObject] = Field(min_length=1)

    @model_validator(mode="after")
    def _ids(self) -> ArucoSection:
        problems = []
        if self.dictionary not in aruco_dictionaries():
            problems.append((("dictionary",), f"unknown ArUco dictionary {self.dictionary!r}; known: "
                                              f"{', '.join(aruco_dictionaries())}"))
        seen: dict[int, str] = {}
        size = dictionary_size(self.dictionary) if not problems else None
        for i, obj in enumerate(self.objects):
            for j, m in enumerate(obj.markers):
                if size is not None and m.id >= size:
                    problems.append((("objects", i, "markers", j, "id"), f"must be below {size}: {self.dictionary} "
                                                                         f"has ids 0 .. {size - 1} (got {m.id})"))
                if m.id in seen:
                    problems.append((("objects", i, "markers", j, "id"), f"marker id {m.id} is already used by "
                                                                         f"{seen[m.id]!r}; ids must be unique"))
                seen.setdefault(m.id, obj.name)
        if problems:
            raise_problems(problems)
        return self


class HardwareConfig(_Model):
    """The whole rig: one driver per role, the cameras, and the safety limits."""

    name: Text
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
        s = self.safety
        reach = workspace_reach_problem(s.workspace_lower_m, s.workspace_upper_m, self.arm.base_in_table.to_pose())
        if reach is not None:
            problems.append((("safety", "workspace_upper_m"), reach))
        if problems:
            raise_problems(problems)
        return self

    # resolved by the loader: the folder relative paths start from
    _base_dir: Path = Path(".")

    def resolve(self, p: Path) -> Path:
        return p if p.is_absolute() else (self._base_dir / p)


def load_hardware_config_text(text: str, source: str = "<string>", base_dir: Path | None = None) -> HardwareConfig:
    """Parse and validate hardware-config YAML ``text``; relative paths start at ``base_dir`` (default cwd)."""
    doc = parse_yaml_text(text, source, HardwareConfigError)
    node, data = doc.node, doc.data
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
    if not path_is(path, "any"):
        raise HardwareConfigError(str(path), [f"{path}: file not found (looked for {safe_resolve(path)}); an example "
                                              f"is {EXAMPLE_CONFIG}"])
    text = read_text_file(path, HardwareConfigError, "hardware config file")
    return load_hardware_config_text(text, str(path), safe_resolve(path).parent)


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
    if not path_is(path, "any"):
        raise ConfigError(f"{path}: pose file not found (run the calibration that writes it)")
    doc = read_yaml_file(path, PoseFileError, "pose file")
    doc.refuse_duplicates(PoseFileError)
    data = doc.data
    if not isinstance(data, dict) or not isinstance(data.get(key), dict):
        raise PoseFileError(str(path), [f"{path}: expected a mapping {key}: {{position_m: [x, y, z], quat_wxyz: "
                                        f"[w, x, y, z]}}"])
    try:
        t = Transform.model_validate(data[key])
    except ValidationError as exc:
        raise PoseFileError(str(path), problems_from_validation_error(exc, Transform, data[key], _child(doc.node, key),
                                                                      str(path))) from None
    bad = _far(t, (), MAX_CAMERA_DISTANCE_M, "the pose")
    if bad:
        raise PoseFileError(str(path), [f"{path}: {key}.position_m: {bad[0][1]}"])
    return t.to_pose()


class PoseFileError(ConfigError):
    """A calibration pose file could not be read; ``problems`` has one line per problem."""

    def __init__(self, path: str, problems: list[str]):
        self.path, self.problems = path, list(problems)
        super().__init__("\n  - ".join([f"invalid pose file {path}: {len(self.problems)} problem(s)", *self.problems]))


def _child(node: yaml.Node | None, key: str) -> yaml.Node | None:
    if isinstance(node, yaml.MappingNode):
        return next((v for k, v in node.value if k.value == key), None)
    return None

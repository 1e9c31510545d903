"""Configuration of the simulated world (units in names; defaults sized for a 2-core CPU)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import get_args

import numpy as np

from .. import allegro
from ..arm_reach import ArmReachConfig
from ..control import CONTROL_HZ
from ..errors import check_choice
from ..geometry import Pose3D
from ..interfaces.arm import ArmKind, ArmLimits, WorkspaceBounds
from ..models.allegro_hand import HandModelConfig
from ..models.fr3 import Fr3Config
from ..models.fr3_ik import Fr3IkConfig, Fr3IkSolution, rest_posture

ARM_KINDS: tuple[str, ...] = get_args(ArmKind)

FR3_BASE_IN_TABLE_M = (-0.70, 0.0, 0.0)
"""Default FR3 base (link0 mounting face) in the table frame (m): on the robot's side (-x), at the table
top's level, 20 cm behind the near edge of the built-in 1.0 m table, 35 cm behind the home wrist pose. Nearer
the table the home pose folds the elbow to its limit (joint 4 within 0.03 rad of it at 10 cm behind the
edge); from here the arm holds the hand fingers-down out to x = about 0.05 m, the near half of the built-in
table (``docs/hardware.md``). A per-rig calibration value: set ``WorldConfig.fr3``."""


def default_fr3() -> Fr3IkConfig:
    """The FR3 at :data:`FR3_BASE_IN_TABLE_M`, default mount and IK settings."""
    return Fr3IkConfig(arm=Fr3Config(base_position_m=FR3_BASE_IN_TABLE_M))


@dataclass(frozen=True)
class CameraSpec:
    """A simulated RGB-D camera: position and look-at point in the table frame (m)."""

    name: str
    position_m: tuple[float, float, float]
    lookat_m: tuple[float, float, float]
    fovy_deg: float = 58.0
    """Vertical field of view; 58 deg matches the D435i depth imager."""
    width: int = 640
    height: int = 480
    near_m: float = 0.05
    far_m: float = 3.0


def default_cameras(table_size_m: tuple[float, float], width: int = 640, height: int = 480) -> tuple[CameraSpec, ...]:
    """Three cameras placed as in the paper's Fig. 9: one near the arm's elbow looking down on the
    table, two on opposite sides. The robot stands at -x."""
    sx, sy = table_size_m
    return (
        CameraSpec("elbow", (-sx / 2 - 0.05, 0.0, 0.95), (0.05, 0.0, 0.0), width=width, height=height),
        CameraSpec("left", (0.05, sy / 2 + 0.45, 0.55), (0.05, 0.0, 0.0), width=width, height=height),
        CameraSpec("right", (0.05, -sy / 2 - 0.45, 0.55), (0.05, 0.0, 0.0), width=width, height=height),
    )


@dataclass(frozen=True)
class WorldConfig:
    """How the MuJoCo world is built and stepped.

    The physics timestep is ``1 / (control_hz * substeps)`` (1.96 ms by default: <= 2 ms, and an integer
    number of steps per 30 Hz control period).
    """

    control_hz: float = CONTROL_HZ
    substeps: int = 17
    hand: HandModelConfig = field(default_factory=HandModelConfig)
    arm_limits: ArmLimits = field(default_factory=ArmLimits)
    workspace: WorkspaceBounds = field(default_factory=WorkspaceBounds)
    home_wrist_pose: Pose3D = field(
        default_factory=lambda: Pose3D(np.array([-0.35, 0.0, 0.30]), allegro.FINGERS_DOWN_QUAT.copy())
    )
    home_hand_rad: tuple[float, ...] = tuple(allegro.HOME_POSE_RAD)
    max_hand_speed_rad_s: float = allegro.MAX_JOINT_SPEED_RAD_S
    """Joint setpoints move to new targets at no more than this speed."""
    cameras: tuple[CameraSpec, ...] | None = None
    """None: :func:`default_cameras` for the scene's table."""
    camera_width: int = 640
    camera_height: int = 480
    table_thickness_m: float = 0.04
    floor_z_m: float = -0.75
    """Height of the floor plane that catches objects pushed off the table (m)."""
    wrist_weld_solref: tuple[float, float] = (0.01, 1.0)
    """Stiffness of the weld between the commanded wrist (mocap) and the hand (timeconst s, dampratio)."""
    object_condim: int = 3
    """Contact dimensionality object-surface: 3 = sliding friction (resting objects have several contact
    points, which resist spinning already); 4 adds torsional friction per point (about 15% slower)."""
    torsional_friction_m: float = 0.005
    """Torsional friction coefficient (m) used when ``object_condim`` >= 4."""
    solver_iterations: int = 30
    arm: ArmKind = "floating"
    fr3: Fr3IkConfig = field(default_factory=default_fr3)
    """The arm, its mount and IK when ``arm == "fr3"`` (its table box is replaced by the scene's table)."""
    arm_reach: ArmReachConfig = field(default_factory=ArmReachConfig)
    """The FR3's reachability check on every wrist command (clamp or refuse)."""
    arm_ik_substeps: int | None = None
    """Physics steps per IK tick of the simulated FR3 (joint targets are interpolated in between);
    None: ``substeps`` (one tick per control period, 30 Hz)."""

    @property
    def timestep_s(self) -> float:
        return 1.0 / (self.control_hz * self.substeps)

    def __post_init__(self) -> None:
        if self.timestep_s > 0.002 + 1e-12:
            raise ValueError(
                f"WorldConfig: physics timestep {self.timestep_s * 1e3:.2f} ms exceeds 2 ms; "
                "raise substeps or lower control_hz"
            )
        if len(self.home_hand_rad) != allegro.NUM_JOINTS:
            raise ValueError(f"WorldConfig.home_hand_rad needs {allegro.NUM_JOINTS} values")
        check_choice(self.arm, ARM_KINDS, "WorldConfig.arm")
        if self.arm_ik_substeps is not None and self.arm_ik_substeps < 1:
            raise ValueError(f"WorldConfig.arm_ik_substeps must be >= 1, got {self.arm_ik_substeps}")

    def fr3_for(self, table_size_m: tuple[float, float]) -> Fr3IkConfig:
        """The FR3 IK config with the scene's table top (extents m) as its collision box."""
        return replace(self.fr3, table_size_m=tuple(float(v) for v in table_size_m),
                       table_thickness_m=self.table_thickness_m)

    def fr3_at_rest(self, table_size_m: tuple[float, float]) -> tuple[Fr3IkConfig, Fr3IkSolution]:
        """:meth:`fr3_for` with its redundancy pulled to the rest posture at ``home_wrist_pose``
        (:func:`~hardware.models.fr3_ik.rest_posture`), and that solution (its errors say whether the arm
        holds the home pose at all)."""
        fr3 = self.fr3_for(table_size_m)
        home = rest_posture(fr3, self.home_wrist_pose)
        return replace(fr3, rest_rad=tuple(home.q_rad.tolist())), home


def object_body_name(name: str) -> str:
    """The MuJoCo body of the scene object ``name`` (its free joint is this plus ``_free``)."""
    return "obj_" + name.replace(" ", "_")

"""Configuration of the simulated world (units in names; defaults sized for a 2-core CPU)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import allegro
from ..control import CONTROL_HZ
from ..geometry import Pose3D
from ..interfaces.arm import ArmLimits, WorkspaceBounds
from ..models.allegro_hand import HandModelConfig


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


def object_body_name(name: str) -> str:
    """The MuJoCo body of the scene object ``name`` (its free joint is this plus ``_free``)."""
    return "obj_" + name.replace(" ", "_")

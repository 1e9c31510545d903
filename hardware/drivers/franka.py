"""Franka FR3 arm through franky-control (``pip install 'dexmove[hardware]'``; imported at connect).

DexMove commands the wrist pose in the table frame at 30 Hz. Each target becomes an absolute
``franky.CartesianMotion`` sent with ``robot.move(motion, asynchronous=True)``: a new motion preempts the
running one and franky's Ruckig generator replans from the current state at 1 kHz, inside the
``relative_dynamics_factor`` (a fraction of the robot's velocity, acceleration and jerk limits).

Frames: ``base_in_table`` is T_table_base (the robot base in the table frame, from calibration);
``wrist_in_flange`` is T_ee_wrist, DexMove's wrist frame (the hand's mounting flange, +z along the
fingers) in franky's end-effector frame. franky's ``Affine`` holds a translation (m) and a quaternion in
(x, y, z, w) order; DexMove's are (w, x, y, z).

Errors: a reflex or network error from franky latches the stop and raises
:class:`~hardware.errors.DeviceError`; :meth:`FrankaArm.recover` calls ``recover_from_errors()`` and re-arms.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from types import ModuleType

import numpy as np

from ..arm_reach import ArmReach, ArmReachConfig
from ..errors import ConfigError, DeviceError, StaleSensorError
from ..geometry import Pose3D
from ..interfaces import Arm
from ..interfaces.arm import ArmLimits, WorkspaceBounds
from ..models.fr3_ik import Fr3IkConfig
from ..optional import require
from ..types import ArmState

logger = logging.getLogger(__name__)


def to_xyzw(quat_wxyz: np.ndarray) -> np.ndarray:
    w, x, y, z = np.asarray(quat_wxyz, float)
    return np.array([x, y, z, w])


def from_xyzw(quat_xyzw: np.ndarray) -> np.ndarray:
    x, y, z, w = np.asarray(quat_xyzw, float)
    return np.array([w, x, y, z])


@dataclass(frozen=True)
class FrankaConfig:
    """Connection, frames and dynamics of the FR3."""

    address: str = "172.16.0.2"
    """The robot's FCI address (hostname or IP)."""
    relative_dynamics_factor: float = 0.1
    """Fraction (0, 1] of the robot's velocity/acceleration/jerk limits franky plans with."""
    base_in_table: Pose3D = field(default_factory=Pose3D.identity)
    wrist_in_flange: Pose3D = field(default_factory=Pose3D.identity)
    workspace: WorkspaceBounds = field(default_factory=WorkspaceBounds)
    limits: ArmLimits = field(default_factory=ArmLimits)
    stale_after_s: float = 0.1
    recover_on_connect: bool = True
    reach: ArmReachConfig | None = field(default_factory=ArmReachConfig)
    """The reachability check every wrist target passes before it is sent (:mod:`hardware.arm_reach`, the
    same as the simulated FR3's): a target the arm cannot hold within the joint limits and clear of the
    table is clamped to the nearest reachable pose on the way, or refused (``mode="refuse"``). None: off."""

    def __post_init__(self) -> None:
        if not 0 < self.relative_dynamics_factor <= 1:
            raise ConfigError(f"FrankaConfig.relative_dynamics_factor must be in (0, 1], got "
                              f"{self.relative_dynamics_factor}")


class FrankaArm(Arm):
    """The FR3's wrist as a Cartesian pose servo (see the module docstring)."""

    def __init__(self, config: FrankaConfig | None = None, name: str = "franka", module: ModuleType | None = None):
        self.config = config or FrankaConfig()
        super().__init__(name, self.config.workspace, self.config.limits)
        self._module = module
        self._franky: ModuleType | None = None
        self.robot = None
        self._target: Pose3D | None = None
        self._T_base_table = self.config.base_in_table.inverse()
        self._T_wrist_ee = self.config.wrist_in_flange.inverse()
        self.reach: ArmReach | None = None
        if self.config.reach is not None:
            ik = Fr3IkConfig.for_rig(self.config.base_in_table, self.config.wrist_in_flange)
            self.reach = ArmReach(ik, self.config.reach, self.config.limits, self.config.workspace)

    # ------------------------------------------------------------------ lifecycle
    def _connect(self) -> None:
        franky = self._module or require("franky", "the Franka FR3 driver (franky-control)")
        self._franky = franky
        try:
            robot = franky.Robot(self.config.address)
            if self.config.recover_on_connect:
                robot.recover_from_errors()
            robot.relative_dynamics_factor = self.config.relative_dynamics_factor
        except Exception as e:  # noqa: BLE001 - franky raises its own and RuntimeError types
            raise DeviceError(f"Franka {self.name!r}: cannot connect to the robot at {self.config.address} "
                              f"({type(e).__name__}: {e}); check the network, that FCI is enabled in Desk and the "
                              "brakes are open") from e
        self.robot = robot
        self._target = None
        if self.reach is not None:
            ee = robot.current_cartesian_state.pose.end_effector_pose
            start = self.reach.start_at(self.flange_to_table(Pose3D(np.asarray(ee.translation, float),
                                                                    from_xyzw(ee.quaternion))))
            if not start.reachable:
                logger.warning("Franka %r: the IK model puts the measured wrist pose %s from anything it reaches: "
                               "check base_in_table and wrist_in_flange", self.name, start.describe())

    def _close(self) -> None:
        try:
            self.robot.join_motion()
        except Exception:  # noqa: BLE001 - closing: a failed last motion is already reported
            pass
        self.robot = None

    @property
    def dynamics_factor(self) -> float:
        return float(self.robot.relative_dynamics_factor) if self.robot is not None else \
            self.config.relative_dynamics_factor

    def set_dynamics_factor(self, factor: float) -> None:
        """Change the relative dynamics factor (0, 1] for the following motions."""
        self.require_connected()
        if not 0 < factor <= 1:
            raise ConfigError(f"Franka {self.name!r}: relative dynamics factor must be in (0, 1], got {factor}")
        self.robot.relative_dynamics_factor = float(factor)

    # ------------------------------------------------------------------ frames
    def table_to_flange(self, wrist_in_table: Pose3D) -> Pose3D:
        """T_base_ee for a wrist target T_table_wrist."""
        return self._T_base_table.compose(wrist_in_table).compose(self._T_wrist_ee)

    def flange_to_table(self, ee_in_base: Pose3D) -> Pose3D:
        """T_table_wrist for a measured T_base_ee."""
        return self.config.base_in_table.compose(ee_in_base).compose(self.config.wrist_in_flange)

    # ------------------------------------------------------------------ commands
    def _fail(self, what: str, e: Exception) -> DeviceError:
        self._stopped, self._stop_reason = True, f"franky error: {e}"
        return DeviceError(f"Franka {self.name!r}: {what} failed ({type(e).__name__}: {e}); the arm is stopped, "
                           "call recover() after checking the robot")

    def reachable(self, pose: Pose3D) -> bool:
        return super().reachable(pose) and (self.reach is None or self.reach.reachable(pose))

    def can_follow(self, path: Sequence[Pose3D]) -> bool:
        return super().can_follow(path) and (self.reach is None or self.reach.can_follow(path))

    def _command(self, pose: Pose3D) -> Pose3D:
        fr = self._franky
        if self.reach is not None:
            pose, chk = self.reach.apply(pose, f"Franka {self.name!r}")
            if chk.branch_change:  # held only in another posture branch: a joint-space move there
                try:
                    self.robot.move(fr.JointMotion([float(v) for v in chk.q_rad]), asynchronous=True)
                except Exception as e:  # noqa: BLE001
                    raise self._fail("joint move", e) from e
                self._target = pose
                return pose
        T = self.table_to_flange(pose)
        motion = fr.CartesianMotion(fr.Affine(T.position, to_xyzw(T.quat)), fr.ReferenceType.Absolute)
        try:
            self.robot.move(motion, asynchronous=True)
        except Exception as e:  # noqa: BLE001
            raise self._fail("move", e) from e
        self._target = pose
        return pose

    def _halt(self) -> None:
        fr = self._franky
        try:
            self.robot.move(fr.CartesianStopMotion(), asynchronous=True)
        except Exception:  # noqa: BLE001 - the stop must not raise: fall back to aborting the motion
            self.robot.stop()
        self._target = None

    def recover(self) -> None:
        """Clear a reflex (``recover_from_errors``) and re-arm; the arm holds where it is."""
        self.require_connected()
        try:
            self.robot.recover_from_errors()
        except Exception as e:  # noqa: BLE001
            raise DeviceError(f"Franka {self.name!r}: error recovery failed ({type(e).__name__}: {e})") from e
        self._target = None
        self.clear_stop()

    def read_state(self) -> ArmState:
        self.require_connected()
        try:
            cs = self.robot.current_cartesian_state
        except Exception as e:  # noqa: BLE001
            raise StaleSensorError(f"Franka {self.name!r}: cannot read the robot state ({type(e).__name__}: {e})") from e
        stamp = time.monotonic()
        ee = cs.pose.end_effector_pose
        wrist = self.flange_to_table(Pose3D(np.asarray(ee.translation, float), from_xyzw(ee.quaternion)))
        twist = cs.velocity.end_effector_twist
        R = self.config.base_in_table.rotation
        lin, ang = R @ np.asarray(twist.linear, float), R @ np.asarray(twist.angular, float)
        target = self._target or wrist
        return ArmState(stamp, wrist, target, lin, ang, bool(self.robot.is_in_control))

"""The simulated FR3's controller: the Cartesian wrist command through differential IK to joint servos.

Each servo tick (every ``ticks`` physics steps: once per 30 Hz control period by default) takes the pose
the speed-limited wrist command (the mocap body) will have reached at the end of the tick, runs one
velocity- and joint-limited IK step (:meth:`hardware.models.fr3_ik.Fr3Ik.step`) from the previous joint
target, and the position servos then follow joint targets interpolated linearly over the tick's physics
steps (with velocity feedforward). The IK integrates on the commanded joints, not the measured ones, so a
push that deflects the arm is resisted by the servo stiffness as on the real robot, and no error
accumulates. A joint-space move (:meth:`Fr3Servo.move_joints`, for a target held only in another posture
branch: :mod:`hardware.arm_reach`) replaces the IK steps with a cosine profile until it arrives.

:class:`ArmWatch` measures what a real run would worry about: control periods with an arm link (not the
hand) touching an object or the table, joints at their limits, and the peak joint speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from ..geometry import Pose3D
from ..models.fr3_ik import Fr3Ik, Fr3IkConfig, Fr3IkSolution
from ..models.fr3_kinematics import JOINT_LOWER_RAD, JOINT_UPPER_RAD, VELOCITY_LIMIT_RAD_S

__all__ = ["ArmServoState", "ArmWatch", "Fr3Servo"]

SETTLED_STEP_RAD = 1e-5
"""A tick that moves no joint target more than this (rad) leaves the arm settled."""


@dataclass(frozen=True)
class ArmServoState:
    """Snapshot of the servo's own state (for :meth:`hardware.sim.world.SimWorld.get_state`)."""

    q_from: np.ndarray
    q_to: np.ndarray
    phase: int
    joint_move: tuple[np.ndarray, np.ndarray, float, float] | None = None
    """(start, goal, duration s, elapsed s) of a joint-space move."""


class Fr3Servo:
    """IK ticks and interpolated joint targets for the FR3 of a compiled world."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, config: Fr3IkConfig, ticks: int):
        self.model, self.data = model, data
        self.ik = Fr3Ik(config)
        names = self.ik.joint_names
        self.qadr = np.array([model.joint(n).qposadr[0] for n in names])
        self.dadr = np.array([model.joint(n).dofadr[0] for n in names])
        self.actuators = np.array([model.actuator(n).id for n in names])
        self.ticks = int(ticks)
        self.lead_s = config.arm.kv()[0] / config.arm.kp_nm_per_rad[0]
        """kv / kp of the servos (s): the joint target leads by this times the target speed, so the servos
        track a moving target without lag (velocity feedforward, as the FR3's joint controller has)."""
        self._lead = 0.0
        self._q_from = self._q_to = self.ik.rest_rad.copy()
        self._step = np.zeros_like(self._q_to)
        self._phase = 0
        self._moving = False
        self._joint_move: tuple[np.ndarray, np.ndarray, float, float] | None = None
        self.commanded_pose: Pose3D | None = None
        """During a joint-space move: the wrist pose of the current joint target (else None)."""

    # ------------------------------------------------------------------ placement
    def place(self, pose: Pose3D, seed_rad: np.ndarray | None = None) -> Fr3IkSolution:
        """Put the arm at rest where its wrist comes nearest ``pose`` (no mj_forward)."""
        sol = self.ik.solve(pose, self.ik.rest_rad if seed_rad is None else seed_rad, iterations=200)
        self.data.qpos[self.qadr] = sol.q_rad
        self.data.qvel[self.dadr] = 0.0
        self.data.ctrl[self.actuators] = sol.q_rad
        self._q_from = self._q_to = sol.q_rad.copy()
        self._step = np.zeros_like(self._q_to)
        self._phase = 0
        self._moving = False
        self._joint_move = self.commanded_pose = None
        return sol

    def move_joints(self, q_goal_rad: np.ndarray, duration_s: float) -> None:
        """A joint-space move to ``q_goal_rad`` (7,) in ``duration_s``: every joint on the same smooth
        (cosine) profile, so the speeds start and end at zero and peak at pi/2 times their mean; the
        Cartesian command is followed again once it has arrived."""
        q_goal = np.clip(np.asarray(q_goal_rad, float), self.ik.lower_rad, self.ik.upper_rad)
        self._joint_move = (self._q_to.copy(), q_goal, max(float(duration_s), 1e-6), 0.0)

    def end_joint_move(self) -> None:
        """Drop a joint-space move: the Cartesian command is followed again from the current joint target."""
        self._joint_move = self.commanded_pose = None

    @property
    def in_joint_move(self) -> bool:
        return self._joint_move is not None

    # ------------------------------------------------------------------ servo loop
    def substep(self, lookahead, dt_s: float) -> bool:
        """Set this physics step's joint targets. ``lookahead(duration_s)`` is the commanded wrist pose
        ``duration_s`` from now. Returns True while the joint targets still move."""
        if self._phase == 0:
            self._q_from = self._q_to
            if self._joint_move is not None:
                start, goal, duration, elapsed = self._joint_move
                elapsed = min(elapsed + self.ticks * dt_s, duration)
                self._q_to = start + (goal - start) * (0.5 - 0.5 * math.cos(math.pi * elapsed / duration))
                self.commanded_pose = self.ik.forward(self._q_to)
                self._joint_move = None if elapsed >= duration else (start, goal, duration, elapsed)
            else:
                self.commanded_pose = None
                self._q_to = self.ik.step(self._q_from, lookahead((self.ticks - 1) * dt_s), self.ticks * dt_s)
            self._step = self._q_to - self._q_from
            self._moving = bool(np.max(np.abs(self._step)) > SETTLED_STEP_RAD)
            self._lead = self.lead_s / (self.ticks * dt_s)
        self._phase += 1
        # joint target plus velocity feedforward: kp (q* + kv/kp qd* - q) - kv qd = kp (q* - q) + kv (qd* - qd)
        self.data.ctrl[self.actuators] = self._q_from + self._step * (self._phase / self.ticks + self._lead)
        if self._phase == self.ticks:
            self._phase = 0
        return self._moving or self._phase != 0

    def get_state(self) -> ArmServoState:
        move = None if self._joint_move is None else (self._joint_move[0].copy(), self._joint_move[1].copy(),
                                                         *self._joint_move[2:])
        return ArmServoState(self._q_from.copy(), self._q_to.copy(), self._phase, move)

    def set_state(self, state: ArmServoState) -> None:
        self._q_from, self._q_to, self._phase = state.q_from.copy(), state.q_to.copy(), state.phase
        m = state.joint_move
        self._joint_move = None if m is None else (m[0].copy(), m[1].copy(), m[2], m[3])
        self.commanded_pose = self.ik.forward(self._q_to) if m is not None else None
        self._step = self._q_to - self._q_from
        self._moving = bool(np.max(np.abs(self._step)) > SETTLED_STEP_RAD)

    # ------------------------------------------------------------------ readings
    def joint_positions(self) -> np.ndarray:
        """(7,) measured joint angles (rad)."""
        return self.data.qpos[self.qadr].copy()

    def joint_velocities(self) -> np.ndarray:
        """(7,) measured joint speeds (rad/s)."""
        return self.data.qvel[self.dadr].copy()

    def joint_targets(self) -> np.ndarray:
        """(7,) the servos' current targets (rad)."""
        return self.data.ctrl[self.actuators].copy()

    def ik_target(self) -> np.ndarray:
        """(7,) the joint angles the IK has reached at the end of this tick (rad), without the velocity
        feedforward: where the next IK tick starts from."""
        return self._q_to.copy()


KEPT_PAIRS = 6
"""Distinct contact pairs an :class:`ArmWatch` keeps of each kind (the first seen)."""


def _remember(seen: list[str], pairs: list[str]) -> None:
    """Add the ``pairs`` not in ``seen`` yet, up to :data:`KEPT_PAIRS` in all."""
    for p in pairs:
        if p not in seen and len(seen) < KEPT_PAIRS:
            seen.append(p)


class ArmWatch:
    """Per control period: arm-link contacts, joints at a limit, joint speeds (see the module docstring)."""

    def __init__(self, world, limit_margin_rad: float = 0.02):
        self.world = world
        self.limit_margin_rad = float(limit_margin_rad)
        self.periods = 0
        self.contact_periods = 0
        self.limit_periods = 0
        self.peak_speed_rad_s = 0.0
        self.peak_speed_fraction = 0.0
        self.contact_pairs: list[str] = []
        self.self_contact_periods = 0
        self.self_contact_pairs: list[str] = []
        self.limit_joints: set[int] = set()

    def observe(self) -> None:
        """Look at the world now (call once per control period)."""
        servo = self.world.arm_servo
        if servo is None:
            return
        self.periods += 1
        pairs, own = self.world.arm_contact_pairs()
        if pairs:
            self.contact_periods += 1
            _remember(self.contact_pairs, pairs)
        if own:
            self.self_contact_periods += 1
            _remember(self.self_contact_pairs, own)
        q = servo.joint_positions()
        at = (q < JOINT_LOWER_RAD + self.limit_margin_rad) | (q > JOINT_UPPER_RAD - self.limit_margin_rad)
        if np.any(at):
            self.limit_periods += 1
            self.limit_joints.update(int(j) + 1 for j in np.flatnonzero(at))
        v = np.abs(servo.joint_velocities())
        self.peak_speed_rad_s = max(self.peak_speed_rad_s, float(v.max()))
        self.peak_speed_fraction = max(self.peak_speed_fraction, float(np.max(v / VELOCITY_LIMIT_RAD_S)))

    def summary(self) -> dict:
        """JSON-ready: ``arm_link_contacts`` (control periods with an arm link touching an object or the
        table), ``arm_self_contacts`` (periods with two of its links touching), ``arm_limit_hits`` (periods
        with a joint within the margin of a limit), peak joint speed."""
        return {
            "arm_link_contacts": self.contact_periods, "arm_contact_pairs": list(self.contact_pairs),
            "arm_self_contacts": self.self_contact_periods, "arm_self_contact_pairs": list(self.self_contact_pairs),
            "arm_limit_hits": self.limit_periods, "arm_limit_joints": sorted(self.limit_joints),
            "arm_peak_joint_speed_rad_s": round(self.peak_speed_rad_s, 4),
            "arm_peak_joint_speed_fraction": round(self.peak_speed_fraction, 4),
        }

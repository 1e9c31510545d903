"""Can the FR3 hold this wrist pose? One check for the simulated arm and the real Franka driver.

:class:`ArmReach` solves the arm's IK (:class:`hardware.models.fr3_ik.Fr3Ik`: joint limits with a margin,
the arm's links clear of the table) for each commanded wrist pose, warm-started from the previous
answer. A pose held only in another posture branch (joint 7 turned the other way round: a hand yaw near
half a turn from home) is reached by a joint-space move when it is a new target, not a streamed step. A
pose the IK cannot hold within ``tol_m`` / ``tol_rad`` is **clamped** to the last reachable pose on the
way to it from the previous command (the clamp is counted and logged) or **refused**
(:class:`~hardware.errors.SafetyError`, nothing moves), by ``mode`` - the safety layer's limit policy.
Both :class:`~hardware.sim.devices.SimArm` (``arm: fr3``) and :class:`~hardware.drivers.franka.FrankaArm`
run it inside ``command_wrist_pose``, so a pose that passes in simulation passes the real driver's check.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .control import CONTROL_PERIOD_S
from .errors import ConfigError, SafetyError
from .geometry import Pose3D, axis_angle_to_quat, quat_conj, quat_mul, quat_to_axis_angle
from .interfaces.arm import ArmLimits, WorkspaceBounds
from .models.fr3_ik import Fr3Ik, Fr3IkConfig, Fr3IkSolution
from .safety import LimitMode

__all__ = ["ArmReach", "ArmReachConfig", "ReachCheck"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class ArmReachConfig:
    """Tolerances of the reachability check (metres, radians) and what to do beyond them."""

    tol_m: float = 0.002
    tol_rad: float = 0.02
    iterations: int = 20
    """IK steps per solve, warm-started from the previous answer."""
    bisections: int = 6
    """Halvings of the way from the previous answer to an unreachable pose (its clamp is then within
    1/64 of that way of the farthest reachable point on it)."""
    mode: LimitMode = "clamp"
    branch_move_m: float = 0.05
    branch_move_rad: float = 0.5
    """A target at least this far (m) or turned this much (rad) from the previous one, which the arm can
    hold only in another posture branch (joint 7 turned the other way round), is reached by a joint-space
    move to that posture. Nearer targets - a streamed push - stay in the current branch (clamped at its
    limit) rather than swing the hand round in contact."""

    def __post_init__(self) -> None:
        if not (self.tol_m > 0 and self.tol_rad > 0 and math.isfinite(self.tol_m) and math.isfinite(self.tol_rad)):
            raise ConfigError(f"ArmReachConfig: tolerances must be > 0 and finite, got {self.tol_m} m, {self.tol_rad} rad")
        if self.iterations < 1 or self.bisections < 1:
            raise ConfigError(f"ArmReachConfig: iterations and bisections must be >= 1, got {self.iterations}, "
                              f"{self.bisections}")
        if self.mode not in ("clamp", "refuse"):
            raise ConfigError(f"ArmReachConfig.mode must be 'clamp' or 'refuse', got {self.mode!r}")


@dataclass(frozen=True)
class ReachCheck:
    """The answer for one wrist pose."""

    reachable: bool
    nearest: Pose3D
    """The pose the arm holds nearest the one asked for (table frame)."""
    position_error_m: float
    rotation_error_rad: float
    q_rad: np.ndarray
    """(7,) the joint angles that hold ``nearest``."""
    branch_change: bool = False
    """Reachable only in another posture branch than the previous answer's: the arm gets there by a
    joint-space move to ``q_rad``, not by following the Cartesian path."""

    def describe(self) -> str:
        return f"{self.position_error_m * 1e3:.0f} mm / {math.degrees(self.rotation_error_rad):.1f} deg"


SETTLE_TICKS = 15
"""Servo ticks at a new target after its path, in :meth:`ArmReach._along` (half a second at 30 Hz)."""
BRANCH_TURNS_RAD = (math.pi / 2, -math.pi / 2, math.pi, -math.pi)
"""Joint-7 offsets of the rest posture tried as further IK seeds: a hand yaw near half a turn from home is
reachable the other way round, where a local IK from the current posture runs into joint 7's limit."""
FOLLOW_STEP_M = 0.03
FOLLOW_STEP_RAD = 0.25
"""Largest step (m, rad) of the path :meth:`ArmReach.can_follow` checks."""
SWEEP_SAMPLES = 12
SWEEP_DIP_M = 0.02
"""A joint-space move is checked at this many points of its path; the wrist may dip this far below the
lower of its two ends."""


def _between(start: Pose3D, end: Pose3D, rel_rotvec: np.ndarray, f: float) -> Pose3D:
    """The pose a fraction ``f`` of the way from ``start`` to ``end``: straight line, and the rotation
    ``rel_rotvec`` (axis-angle of end relative to start) scaled by ``f``."""
    return Pose3D(start.position + f * (end.position - start.position),
                  quat_mul(axis_angle_to_quat(f * rel_rotvec), start.quat))


class ArmReach:
    """The reachability check of one arm (stateful: warm-started; not thread-safe)."""

    def __init__(self, ik: Fr3Ik | Fr3IkConfig | None = None, config: ArmReachConfig | None = None,
                 limits: ArmLimits | None = None, workspace: WorkspaceBounds | None = None):
        self.ik = ik if isinstance(ik, Fr3Ik) else Fr3Ik(ik)
        self.config = config or ArmReachConfig()
        self.limits = limits or ArmLimits()
        """The wrist's speed limits (the path a new target is followed along is timed with them)."""
        self.workspace = workspace or WorkspaceBounds()
        """A joint-space move must keep the wrist in this box all the way (:meth:`_sweep_ok`)."""
        rest = self.ik.rest_rad
        lo, hi = self.ik.lower_rad + 0.02, self.ik.upper_rad - 0.02
        self._seeds = [rest.copy()]
        for turn in BRANCH_TURNS_RAD:
            q = rest.copy()
            q[6] = float(np.clip(q[6] + turn, lo[6], hi[6]))
            self._seeds.append(q)
        self.reset()
        self.clamps = 0
        """Commands clamped so far."""
        self.refusals = 0
        self.branch_changes = 0
        """Commands reached by a joint-space move to another posture branch."""

    def _ok(self, sol) -> bool:
        return sol.position_error_m <= self.config.tol_m and sol.rotation_error_rad <= self.config.tol_rad

    def _other_branch(self, pose: Pose3D, swept: bool = False, any_one: bool = False):
        """A solution from the rest posture or a joint-7-turned one (nearest the current joints), or None;
        with ``swept``, only one whose joint-space move from the current joints passes :meth:`_sweep_ok`;
        with ``any_one``, the first found (enough to know one exists)."""
        best = None
        for seed in self._seeds:
            sol = self.ik.solve(pose, seed, self.config.iterations)
            if not self._ok(sol) or (swept and not self._sweep_ok(sol.q_rad, pose)):
                continue
            if any_one:
                return sol
            if best is None or np.abs(sol.q_rad - self._q).sum() < np.abs(best.q_rad - self._q).sum():
                best = sol
        return best

    def _sweep_ok(self, q_goal: np.ndarray, pose: Pose3D) -> bool:
        """The straight joint-space path from the current joints to ``q_goal`` keeps the wrist in the
        workspace box and no lower than both ends of the move less :data:`SWEEP_DIP_M` (the hand is not
        swept down through what lies between them); checked at :data:`SWEEP_SAMPLES` points."""
        floor = min(float(self._pose.position[2]), float(pose.position[2])) - SWEEP_DIP_M
        for f in np.linspace(0.0, 1.0, SWEEP_SAMPLES)[1:-1]:
            p = self.ik.forward(self._q + f * (q_goal - self._q)).position
            if not self.workspace.contains(p) or p[2] < floor:
                return False
        return True

    def _hold(self, pose: Pose3D) -> Fr3IkSolution | None:
        """A solution holding ``pose``: from the current joints, else in another posture branch; or None."""
        sol = self.ik.solve(pose, self._q, self.config.iterations)
        return sol if self._ok(sol) else self._other_branch(pose, any_one=True)

    def reachable(self, pose: Pose3D) -> bool:
        """Can the arm hold ``pose`` in any posture branch? (No state changes.)"""
        return self._hold(pose) is not None

    def can_follow(self, path: Sequence[Pose3D]) -> bool:
        """Can the arm hold ``path[0]`` (in any posture branch) and from there follow the poses of ``path``,
        straight from each to the next, as a streamed push does - IK warm-started step by step, no
        joint-space move - in steps of at most :data:`FOLLOW_STEP_M` / :data:`FOLLOW_STEP_RAD`? (No state
        changes.)"""
        if not len(path):
            return True
        sol = self._hold(path[0])
        if sol is None:
            return False
        q = sol.q_rad
        for start, end in zip(path[:-1], path[1:], strict=True):
            rel = quat_to_axis_angle(quat_mul(end.quat, quat_conj(start.quat)))
            n = max(1, math.ceil(max(float(np.linalg.norm(end.position - start.position)) / FOLLOW_STEP_M,
                                     float(np.linalg.norm(rel)) / FOLLOW_STEP_RAD)))
            for k in range(1, n + 1):
                sol = self.ik.solve(_between(start, end, rel, k / n), q, self.config.iterations)
                if not self._ok(sol):
                    return False
                q = sol.q_rad
        return True

    def _along(self, pose: Pose3D) -> Fr3IkSolution:
        """Where the arm's servo ends when it follows the straight, speed-limited Cartesian path from the
        previous answer to ``pose``: the servo's own differential-IK steps (velocity limits included) at the
        control rate, then :data:`SETTLE_TICKS` more at the target."""
        start, q = self._pose, self._q
        rel = quat_to_axis_angle(quat_mul(pose.quat, quat_conj(start.quat)))
        dist, ang = float(np.linalg.norm(pose.position - start.position)), float(np.linalg.norm(rel))
        lim = self.limits
        moving = max(1, math.ceil(max(dist / lim.max_linear_speed_m_s, ang / lim.max_angular_speed_rad_s)
                                  / CONTROL_PERIOD_S))
        for k in range(1, moving + SETTLE_TICKS + 1):
            f = min(1.0, k / moving)
            q = self.ik.step(q, pose if f >= 1.0 else _between(start, pose, rel, f), CONTROL_PERIOD_S)
        wrist = self.ik.forward(q)
        return Fr3IkSolution(q, wrist, float(np.linalg.norm(wrist.position - pose.position)),
                             float(wrist.rotation_angle_to(pose)), moving + SETTLE_TICKS)

    def check(self, pose: Pose3D, allow_branch_change: bool = True) -> ReachCheck:
        """Is ``pose`` reachable from the previous answer? With ``allow_branch_change`` (a new target): by
        following the Cartesian path there (:meth:`_along`), or else in another branch
        (:data:`BRANCH_TURNS_RAD`, a joint-space move); without (a streamed step): IK warm-started at the
        previous answer. If not, the nearest reachable pose is the last one on the way from the previous
        answer to ``pose`` (bisection)."""
        cfg = self.config
        sol = self._along(pose) if allow_branch_change else self.ik.solve(pose, self._q, cfg.iterations)
        if self._ok(sol):
            return ReachCheck(True, sol.wrist, sol.position_error_m, sol.rotation_error_rad, sol.q_rad)
        if allow_branch_change:
            other = self._other_branch(pose, swept=True)
            if other is not None:
                return ReachCheck(True, other.wrist, other.position_error_m, other.rotation_error_rad, other.q_rad,
                                  branch_change=True)
        start, best_q, best = self._pose, self._q, None
        rel = quat_to_axis_angle(quat_mul(pose.quat, quat_conj(start.quat)))
        lo, hi = 0.0, 1.0
        for _ in range(cfg.bisections):
            mid = (lo + hi) / 2
            s = self.ik.solve(_between(start, pose, rel, mid), best_q, cfg.iterations)
            if self._ok(s):
                lo, best_q, best = mid, s.q_rad, s
            else:
                hi = mid
        nearest = best.wrist if best is not None else start
        return ReachCheck(False, nearest, float(np.linalg.norm(nearest.position - pose.position)),
                          float(nearest.rotation_angle_to(pose)), best_q.copy())

    def apply(self, pose: Pose3D, who: str) -> tuple[Pose3D, ReachCheck]:
        """The pose to command for ``pose``: itself when reachable (``branch_change`` says whether the arm
        must get there by a joint-space move: only for a target ``branch_move_m`` / ``branch_move_rad`` from
        the previous one), else the nearest reachable pose (``clamp``) or :class:`SafetyError` (``refuse``,
        and the warm start is kept)."""
        cfg = self.config
        far = float(np.linalg.norm(pose.position - self._pose.position)) >= cfg.branch_move_m or \
            pose.rotation_angle_to(self._pose) >= cfg.branch_move_rad
        chk = self.check(pose, allow_branch_change=far)
        if chk.reachable:
            self._q, self._pose = chk.q_rad, pose
            self.branch_changes += chk.branch_change
            return pose, chk
        what = (f"{who}: wrist target {np.round(pose.position, 3).tolist()} m is beyond the FR3's reach (the nearest "
                f"pose it can hold is {chk.describe()} away: joint limits or the table)")
        if cfg.mode == "refuse":
            self.refusals += 1
            raise SafetyError(what + "; refused, nothing moved")
        self.clamps += 1
        logger.debug("%s; clamped", what)
        self._q, self._pose = chk.q_rad, chk.nearest
        return chk.nearest, chk

    def start_at(self, wrist: Pose3D) -> ReachCheck:
        """Start from the measured ``wrist`` pose when the joint angles are not known (a thorough solve from
        the rest posture); returns that solve, whose ``reachable`` says whether the IK model agrees."""
        sol = self.ik.solve(wrist, self.ik.rest_rad, 300)
        self.reset(sol.q_rad)
        return ReachCheck(self._ok(sol), sol.wrist, sol.position_error_m, sol.rotation_error_rad, sol.q_rad)

    def reset(self, q_rad: np.ndarray | None = None) -> None:
        """Start from joint angles ``q_rad`` (default: the rest posture): the warm start, and the pose a
        clamp searches from."""
        self._q = self.ik.rest_rad.copy() if q_rad is None else np.asarray(q_rad, float).copy()
        self._pose = self.ik.forward(self._q)

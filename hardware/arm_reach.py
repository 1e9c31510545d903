"""Can the FR3 hold this wrist pose? One check for the simulated arm and the real Franka driver.

:class:`ArmReach` solves the arm's IK (:class:`hardware.models.fr3_ik.Fr3Ik`: joint limits with a margin,
the arm's links clear of the table) for each commanded wrist pose, warm-started from the previous
answer, and compares the pose the arm can hold with the one asked for. A pose the IK cannot hold within ``tol_m`` /
``tol_rad`` is **clamped** to the last reachable pose on the way to it from the previous command (the clamp is counted
and logged) or **refused** (:class:`~hardware.errors.SafetyError`, nothing moves), by ``mode`` - the
safety layer's limit policy. Both :class:`~hardware.sim.devices.SimArm` (``arm: fr3``) and
:class:`~hardware.drivers.franka.FrankaArm` run it inside ``command_wrist_pose``, so a pose that passes in
simulation passes the real driver's check.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from .errors import ConfigError, SafetyError
from .geometry import Pose3D, axis_angle_to_quat, quat_conj, quat_mul, quat_to_axis_angle
from .models.fr3_ik import Fr3Ik, Fr3IkConfig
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

    def describe(self) -> str:
        return f"{self.position_error_m * 1e3:.0f} mm / {math.degrees(self.rotation_error_rad):.1f} deg"


class ArmReach:
    """The reachability check of one arm (stateful: warm-started; not thread-safe)."""

    def __init__(self, ik: Fr3Ik | Fr3IkConfig | None = None, config: ArmReachConfig | None = None):
        self.ik = ik if isinstance(ik, Fr3Ik) else Fr3Ik(ik)
        self.config = config or ArmReachConfig()
        self.reset()
        self.clamps = 0
        """Commands clamped so far."""
        self.refusals = 0

    def _ok(self, sol) -> bool:
        return sol.position_error_m <= self.config.tol_m and sol.rotation_error_rad <= self.config.tol_rad

    def reachable(self, pose: Pose3D) -> bool:
        """Can the arm hold ``pose``? (IK from the previous answer, then from the rest posture; no state
        changes.)"""
        it = self.config.iterations
        return self._ok(self.ik.solve(pose, self._q, it)) or self._ok(self.ik.solve(pose, self.ik.rest_rad, it))

    def check(self, pose: Pose3D) -> ReachCheck:
        """Is ``pose`` reachable (IK from the previous answer)? If not, the nearest reachable pose is the
        last one on the way from the previous answer to ``pose`` (bisection, ``bisections`` steps)."""
        cfg = self.config
        sol = self.ik.solve(pose, self._q, cfg.iterations)
        if self._ok(sol):
            return ReachCheck(True, sol.wrist, sol.position_error_m, sol.rotation_error_rad, sol.q_rad)
        start, best_q, best = self._pose, self._q, None
        rel = quat_to_axis_angle(quat_mul(pose.quat, quat_conj(start.quat)))
        lo, hi = 0.0, 1.0
        for _ in range(cfg.bisections):
            mid = (lo + hi) / 2
            probe = Pose3D(start.position + mid * (pose.position - start.position),
                           quat_mul(axis_angle_to_quat(mid * rel), start.quat))
            s = self.ik.solve(probe, best_q, cfg.iterations)
            if self._ok(s):
                lo, best_q, best = mid, s.q_rad, s
            else:
                hi = mid
        nearest = best.wrist if best is not None else start
        return ReachCheck(False, nearest, float(np.linalg.norm(nearest.position - pose.position)),
                          float(nearest.rotation_angle_to(pose)), best_q.copy())

    def apply(self, pose: Pose3D, who: str) -> tuple[Pose3D, ReachCheck]:
        """The pose to command for ``pose``: itself when reachable, else the nearest reachable pose
        (``clamp``) or :class:`SafetyError` (``refuse``, and the warm start is kept)."""
        chk = self.check(pose)
        if chk.reachable:
            self._q, self._pose = chk.q_rad, pose
            return pose, chk
        what = (f"{who}: wrist target {np.round(pose.position, 3).tolist()} m is beyond the FR3's reach (the nearest "
                f"pose it can hold is {chk.describe()} away: joint limits or the table)")
        if self.config.mode == "refuse":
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

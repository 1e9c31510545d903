"""The arm as DexMove uses it: a Cartesian wrist (end-effector) pose servo.

The paper's arm (Franka FR3) is commanded in Cartesian space at 30 Hz; each command is the wrist pose
(R_wrist, T_wrist) in the table frame. The controller moves towards the newest target within the speed
limits; a new target pre-empts the previous one.
"""

from __future__ import annotations

import abc
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..errors import ConfigError, SafetyError
from ..geometry import Pose3D
from ..types import ArmState
from .base import Actuator

ArmKind = Literal["floating", "fr3"]
"""What carries the hand in simulation: ``floating`` - a speed-limited free wrist (mocap + weld), fast,
reaches anywhere; ``fr3`` - the Franka FR3 with the hand on its flange, driven by differential IK and
joint servos (:mod:`hardware.sim.arm_servo`)."""


@dataclass(frozen=True)
class WorkspaceBounds:
    """Axis-aligned box (m, table frame) the wrist origin must stay in."""

    lower_m: tuple[float, float, float] = (-0.6, -0.55, 0.0)
    upper_m: tuple[float, float, float] = (0.6, 0.55, 0.6)

    def __post_init__(self) -> None:
        self.validate()

    def validate(self, who: str = "WorkspaceBounds") -> None:
        """Raise :class:`~hardware.errors.ConfigError` unless both corners are 3 finite numbers with
        lower < upper on every axis: an infinite or NaN bound would switch the limit off."""
        try:
            lo, hi = np.asarray(self.lower_m, dtype=float), np.asarray(self.upper_m, dtype=float)
        except (TypeError, ValueError):
            raise ConfigError(f"{who}: bounds must be numbers, got {self.lower_m!r} .. {self.upper_m!r}") from None
        if lo.shape != (3,) or hi.shape != (3,):
            raise ConfigError(f"{who}: bounds must be (x, y, z) each, got {self.lower_m!r} .. {self.upper_m!r}")
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise ConfigError(f"{who}: bounds must be finite, got {lo.tolist()} .. {hi.tolist()} m")
        if not np.all(lo < hi):
            raise ConfigError(f"{who}: lower bounds must be below upper bounds, got {lo.tolist()} .. {hi.tolist()} m")

    def contains(self, p: np.ndarray, tol_m: float = 1e-9) -> bool:
        p = np.asarray(p, dtype=float)
        return bool(np.all(p >= np.asarray(self.lower_m) - tol_m) and np.all(p <= np.asarray(self.upper_m) + tol_m))

    def check(self, p: np.ndarray, who: str) -> None:
        """Raise :class:`SafetyError` naming the axis when ``p`` is outside the box."""
        p = np.asarray(p, dtype=float)
        if not np.all(np.isfinite(p)):
            raise SafetyError(f"{who}: wrist target {p.tolist()} is not finite; command rejected")
        for i, axis in enumerate("xyz"):
            if not (self.lower_m[i] <= p[i] <= self.upper_m[i]):
                raise SafetyError(
                    f"{who}: wrist target {axis}={p[i]:.3f} m is outside the workspace "
                    f"[{self.lower_m[i]:.3f}, {self.upper_m[i]:.3f}] m; command rejected, the arm did not move"
                )


@dataclass(frozen=True)
class ArmLimits:
    """Speed limits the wrist controller enforces."""

    max_linear_speed_m_s: float = 0.25
    max_angular_speed_rad_s: float = 1.5


class Arm(Actuator):
    """Cartesian wrist-pose servo. Implementations: ``SimArm`` (MuJoCo), the Franka driver."""

    workspace: WorkspaceBounds
    limits: ArmLimits

    def __init__(self, name: str, workspace: WorkspaceBounds | None = None, limits: ArmLimits | None = None):
        super().__init__(name)
        self.workspace = workspace or WorkspaceBounds()
        self.limits = limits or ArmLimits()

    def command_wrist_pose(self, pose: Pose3D) -> Pose3D:
        """Set the wrist target (table frame). Returns the target actually applied.

        Raises :class:`SafetyError` (and does not move) when stopped, not finite or outside the workspace.
        """
        self.require_ready()
        self.workspace.check(pose.position, f"{type(self).__name__} {self.name!r}")
        return self._command(pose)

    def reachable(self, pose: Pose3D) -> bool:
        """Could the arm hold the wrist at ``pose`` (table frame)? The workspace box here; arms with a
        kinematic model (the FR3, real or simulated) also check their joint limits and links
        (:mod:`hardware.arm_reach`). A query: nothing moves and nothing is counted."""
        return self.workspace.contains(pose.position)

    def can_follow(self, path: Sequence[Pose3D]) -> bool:
        """Could the arm carry the wrist through the poses of ``path`` (table frame), straight from each to
        the next, without a joint-space move on the way (a push in contact)? Every pose in the workspace
        box here (the box is convex); arms with a kinematic model also follow the path in one posture
        branch (:meth:`hardware.arm_reach.ArmReach.can_follow`). A query: nothing moves, nothing is counted."""
        return all(self.workspace.contains(p.position) for p in path)

    @abc.abstractmethod
    def _command(self, pose: Pose3D) -> Pose3D:
        """Device-specific: start moving to a validated target."""

    @abc.abstractmethod
    def read_state(self) -> ArmState:
        """Measured wrist pose and velocity (timestamped)."""

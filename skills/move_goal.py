"""The goal of every "move object to pose" skill, its pre-motion checks and the success rule.

The goal is a planar pose ``(x, y, yaw)`` of a named object in the table frame (metres, radians).
:func:`check_move_goal` rejects what cannot be attempted - an unknown object, a NaN, a target whose
footprint leaves the table or whose pose leaves the arm's workspace - before anything moves.

**Success (paper Sec. 5.1).** With the commanded displacement ``d`` (m) and rotation ``|dyaw|`` (rad)
between the start and the target, a run succeeds when the final position error is at most
``max(0.10 d, 1 cm)`` and the final yaw error at most ``max(0.10 |dyaw|, 3 deg)``, with no self-collision
(``rule="paper"``). CORN's absolute thresholds, 5 cm and 0.1 rad, are ``rule="corn"``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import Field, field_validator

from hardware.errors import ConfigError
from hardware.geometry import Pose2D
from hardware.rig import Rig

from .base import SkillGoal

SuccessRule = Literal["paper", "corn"]
SUCCESS_RULES: tuple[str, ...] = ("paper", "corn")


class MoveGoal(SkillGoal):
    """Move ``object`` to ``(x, y, yaw)``: table frame, metres and radians (yaw wraps to (-pi, pi])."""

    object: str = Field(min_length=1, description="object name or alias in the scene")
    x: float = Field(allow_inf_nan=False, description="target x, m, table frame")
    y: float = Field(allow_inf_nan=False, description="target y, m, table frame")
    yaw: float = Field(0.0, allow_inf_nan=False, description="target yaw, rad")
    yaw_free: bool = Field(False, description="the final yaw does not matter (an upright cylinder in a task): "
                           "only the position counts, and the skill does not turn the object on purpose")

    @field_validator("yaw")
    @classmethod
    def _wrap(cls, v: float) -> float:
        return float(math.atan2(math.sin(v), math.cos(v)))

    @classmethod
    def from_degrees(cls, object: str, x: float, y: float, yaw_deg: float) -> MoveGoal:
        return cls(object=object, x=x, y=y, yaw=math.radians(yaw_deg))

    @property
    def pose(self) -> Pose2D:
        return Pose2D(self.x, self.y, self.yaw)


def wrap_angle(a: float) -> float:
    """``a`` wrapped to (-pi, pi]."""
    return float(math.atan2(math.sin(a), math.cos(a)))


def resolve_object(rig: Rig, name: str) -> str:
    """The tracker's name for ``name`` (a name or an alias from the scene); ConfigError listing the
    known objects otherwise."""
    known = rig.tracker.object_names
    if name in known:
        return name
    if rig.scene is not None:
        for obj in rig.scene.objects:
            if name.lower() in (n.lower() for n in obj.all_names()) and obj.name in known:
                return obj.name
    raise ConfigError(f"unknown object {name!r}; objects on this rig: {list(known)}")


def check_move_goal(rig: Rig, goal: MoveGoal, table_margin_m: float = 0.0) -> str:
    """Reject a goal that cannot be attempted; returns the resolved object name. Nothing moves here."""
    name = resolve_object(rig, goal.object)
    if rig.scene is not None:
        table = rig.scene.table
        obj = rig.scene.object(name)
        outline = obj.footprint(goal.pose)
        hx, hy = table.half_extents - table_margin_m
        worst = np.max(np.abs(outline) - np.array([hx, hy]), axis=0)
        if np.any(worst > 0):
            raise ConfigError(
                f"target ({goal.x:.3f}, {goal.y:.3f}) m for {name!r} puts the object off the table: its outline "
                f"reaches x={np.max(np.abs(outline[:, 0])):.3f}, y={np.max(np.abs(outline[:, 1])):.3f} m, the table "
                f"spans +-{hx:.3f} x +-{hy:.3f} m")
    bounds = rig.arm.workspace
    lo, hi = np.asarray(bounds.lower_m), np.asarray(bounds.upper_m)
    if not (lo[0] <= goal.x <= hi[0] and lo[1] <= goal.y <= hi[1]):
        raise ConfigError(f"target ({goal.x:.3f}, {goal.y:.3f}) m for {name!r} is outside the arm's workspace "
                          f"x in [{lo[0]:.2f}, {hi[0]:.2f}], y in [{lo[1]:.2f}, {hi[1]:.2f}] m")
    return name


@dataclass(frozen=True)
class Tolerance:
    """Position (m) and yaw (rad) tolerances of one trial."""

    pos_m: float
    yaw_rad: float


def tolerance(start: Pose2D, target: Pose2D, rule: SuccessRule = "paper") -> Tolerance:
    """The success tolerances for moving from ``start`` to ``target`` under ``rule``."""
    if rule == "corn":
        return Tolerance(0.05, 0.1)
    if rule != "paper":
        raise ConfigError(f"unknown success rule {rule!r}; known: {list(SUCCESS_RULES)}")
    dist = math.hypot(target.x - start.x, target.y - start.y)
    turn = abs(wrap_angle(target.yaw - start.yaw))
    return Tolerance(max(0.10 * dist, 0.01), max(0.10 * turn, math.radians(3.0)))


def pose_errors(final: Pose2D, target: Pose2D) -> tuple[float, float]:
    """Position error (m) and absolute yaw error (rad) of ``final`` against ``target``."""
    return math.hypot(final.x - target.x, final.y - target.y), abs(wrap_angle(final.yaw - target.yaw))


def is_success(start: Pose2D, target: Pose2D, final: Pose2D, self_collision: bool = False,
               rule: SuccessRule = "paper", yaw_symmetry: int = 1) -> bool:
    """Paper Sec. 5.1 (or CORN) success. ``yaw_symmetry`` n > 1 treats yaw modulo 2 pi / n (a cylinder
    is symmetric: pass a large n, e.g. 360, and only its position counts)."""
    tol = tolerance(start, target, rule)
    pos_err, yaw_err = pose_errors(final, target)
    if yaw_symmetry > 1:
        period = 2 * math.pi / yaw_symmetry
        yaw_err = abs((final.yaw - target.yaw + period / 2) % period - period / 2)
    return (not self_collision) and pos_err <= tol.pos_m and yaw_err <= tol.yaw_rad

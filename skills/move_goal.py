"""The goal of a move - from the language parser through the task planner to the skill - its pre-motion
checks and the success rule.

:class:`MoveGoal` is a planar pose ``(x, y, yaw)`` of a named object in the table frame (metres,
radians) and ``yaw_free``: the one way to say that the final yaw does not matter (an upright cylinder
in a task). Every comparison of a pose with a goal (:meth:`MoveGoal.errors`, :func:`is_success`) then
ignores the yaw. :func:`check_move_goal` rejects what cannot be attempted - an unknown object, a NaN, a
target whose footprint leaves the table or whose pose leaves the arm's workspace - before anything moves.

**Success (paper Sec. 5.1).** With the commanded displacement ``d`` (m) and rotation ``|dyaw|`` (rad)
between the start and the target, a run succeeds when the final position error is at most
``max(0.10 d, 1 cm)`` and the final yaw error at most ``max(0.10 |dyaw|, 3 deg)``, with no self-collision
(``rule="paper"``). CORN's absolute thresholds, 5 cm and 0.1 rad, are ``rule="corn"``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal, get_args

import numpy as np
from pydantic import Field, field_validator

from hardware.errors import ConfigError
from hardware.geometry import Pose2D, wrap_angle
from hardware.rig import Rig

from .base import Skill, SkillGoal

__all__ = ["MoveGoal", "MoveSkill", "SuccessRule", "Tolerance", "check_move_goal", "is_success", "pose_errors",
           "resolve_object", "tolerance"]

SuccessRule = Literal["paper", "corn"]
SUCCESS_RULES: tuple[str, ...] = get_args(SuccessRule)


class MoveGoal(SkillGoal):
    """Move ``object`` to ``(x, y, yaw)``: table frame, metres and radians (yaw wraps to [-pi, pi])."""

    object: str = Field(min_length=1, description="object name or alias in the scene")
    x: float = Field(allow_inf_nan=False, description="target x, m, table frame")
    y: float = Field(allow_inf_nan=False, description="target y, m, table frame")
    yaw: float = Field(0.0, allow_inf_nan=False, description="target yaw, rad")
    yaw_free: bool = Field(False, description="the final yaw does not matter (an upright cylinder in a task): "
                           "only the position counts, and the skill does not turn the object on purpose")
    explanation: str = Field("", description="why this goal (the parser's or planner's words), for people")

    @field_validator("yaw")
    @classmethod
    def _wrap(cls, v: float) -> float:
        return float(wrap_angle(v))

    @classmethod
    def at(cls, obj: str, pose: Pose2D, explanation: str = "", yaw_free: bool = False) -> MoveGoal:
        """The goal of moving ``obj`` to ``pose``."""
        return cls(object=obj, x=float(pose.x), y=float(pose.y), yaw=float(pose.yaw), yaw_free=yaw_free,
                   explanation=explanation)

    @classmethod
    def from_degrees(cls, object: str, x: float, y: float, yaw_deg: float) -> MoveGoal:
        return cls(object=object, x=x, y=y, yaw=math.radians(yaw_deg))

    @property
    def pose(self) -> Pose2D:
        return Pose2D(self.x, self.y, self.yaw)

    @property
    def yaw_deg(self) -> float:
        return math.degrees(self.yaw)

    def errors(self, pose: Pose2D) -> tuple[float, float]:
        """Position error (m) and absolute yaw error (rad) of ``pose`` against this goal; the yaw error
        is 0 when the yaw is free."""
        pos, yaw = pose_errors(pose, self.pose)
        return pos, 0.0 if self.yaw_free else yaw

    def to_dict(self) -> dict[str, Any]:
        """The CLI's JSON shape: object, x, y (m), yaw_deg, yaw_free, explanation."""
        return {"object": self.object, "x": round(self.x, 4), "y": round(self.y, 4), "yaw_deg": round(self.yaw_deg, 2),
                "yaw_free": self.yaw_free, "explanation": self.explanation}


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


class MoveSkill(Skill[MoveGoal]):
    r"""Base of a skill that moves one object to a pose (what the task layer sends every skill): its goals are
    :class:`MoveGoal`\ s, and :meth:`check_goal` rejects an unknown object or a target off the table or out of
    the arm's workspace (:func:`check_move_goal`) before anything moves. Subclasses implement ``execute``;
    one that rejects more extends ``check_goal``."""

    goal_type = MoveGoal

    def check_goal(self, rig: Rig, goal: MoveGoal) -> None:
        check_move_goal(rig, goal)


@dataclass(frozen=True)
class Tolerance:
    """Position (m) and yaw (rad) tolerances of one move."""

    pos_m: float
    yaw_rad: float

    def holds(self, pos_err_m: float, yaw_err_rad: float, fraction: float = 1.0) -> bool:
        """Whether both errors are within ``fraction`` of the tolerances."""
        return pos_err_m <= fraction * self.pos_m and yaw_err_rad <= fraction * self.yaw_rad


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
    """Position error (m) and absolute yaw error (rad) of ``final`` against the pose ``target``."""
    return math.hypot(final.x - target.x, final.y - target.y), abs(wrap_angle(final.yaw - target.yaw))


def is_success(start: Pose2D, goal: MoveGoal, final: Pose2D, self_collision: bool = False,
               rule: SuccessRule = "paper") -> bool:
    """Paper Sec. 5.1 (or CORN) success of a move from ``start`` that ended at ``final``; only the position
    counts for a goal whose yaw is free."""
    return (not self_collision) and tolerance(start, goal.pose, rule).holds(*goal.errors(final))

"""``nudge_sideways``: move an object sideways by a given distance, composed of another skill.

The goal is the object and a signed distance along the table's +y (the robot's left, m). The skill reads
where the object is, asks the sub-skill (``via``: ``move_object_to_pose`` by default) to move it to the
same x and yaw, ``distance_m`` further along y, through :meth:`skills.SkillContext.run_skill` - the
sub-skill's phases and telemetry reach the caller as ``nudge_sideways/<via>`` events, and a stop or a
cancellation ends both - then measures how far it went.
"""

from __future__ import annotations

from typing import Any

from pydantic import Field

from hardware.errors import ConfigError
from hardware.geometry import Pose2D
from hardware.rig import Rig
from skills import MoveGoal, Skill, SkillContext, SkillGoal, SkillResult
from skills.move_goal import resolve_object
from skills.observation import Observer

MAX_NUDGE_M = 0.3
"""Longest nudge (m): a nudge is a small correction, not a transport."""
SUB_SKILLS = ("move_object_to_pose", "single_contact_push")
"""Skills that can do the pushing (they take a :class:`~skills.MoveGoal`)."""


class NudgeGoal(SkillGoal):
    """Nudge ``object`` by ``distance_m`` along the table's +y (negative: to the robot's right)."""

    object: str = Field(min_length=1, description="object name or alias in the scene")
    distance_m: float = Field(allow_inf_nan=False, description="signed sideways distance, m, table +y")


class NudgeSideways(Skill[NudgeGoal]):
    """Move an object sideways with a sub-skill. ``via`` names it; other options are the sub-skill's own
    (e.g. ``timeout_s=20`` for ``single_contact_push``)."""

    goal_type = NudgeGoal

    def __init__(self, via: str = "move_object_to_pose", **sub_options: Any):
        if via not in SUB_SKILLS:
            raise ConfigError(f"nudge_sideways: via must be one of {list(SUB_SKILLS)}, got {via!r}")
        self.via = via
        self.sub_options = sub_options

    def check_goal(self, rig: Rig, goal: NudgeGoal) -> None:
        resolve_object(rig, goal.object)
        if not 0 < abs(goal.distance_m) <= MAX_NUDGE_M:
            raise ConfigError(f"nudge_sideways: distance_m must be non-zero and at most {MAX_NUDGE_M} m in size, "
                              f"got {goal.distance_m}")

    def execute(self, rig: Rig, goal: NudgeGoal, ctx: SkillContext) -> SkillResult:
        name = resolve_object(rig, goal.object)
        observer = Observer(rig, name)
        ctx.phase("perceive")
        start = observer.read_object().pose
        target = Pose2D(start.x, start.y + goal.distance_m, start.yaw)
        ctx.emit("info", message=f"nudging {name} {100 * goal.distance_m:+.1f} cm sideways with {self.via}")
        sub = ctx.run_skill(self.via, MoveGoal.at(name, target, explanation="nudge sideways"), **self.sub_options)
        ctx.phase("verify")
        end = observer.read_object().pose
        moved = end.y - start.y
        metrics = {"sideways_m": moved, "along_x_m": end.x - start.x, "sub_skill": self.via,
                   "sub_status": sub.status, "sub_duration_s": sub.duration_s}
        return SkillResult(sub.success, f"nudged {name} {100 * moved:+.1f} cm sideways ({self.via}: {sub.message})",
                           metrics=metrics)

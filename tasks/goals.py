"""Task goals: what a parser produces and the executor runs, plus the scene state parsers read.

A goal is a :class:`skills.move_goal.MoveGoal` - ``(object, x, y, yaw)`` in the table frame (metres,
radians), ``yaw_free`` and a short explanation - the same object from the parser to the skill; a
:class:`GoalSet` is the ordered goals of one command. :class:`SceneState` is what a
parser grounds language against: the scene file plus the current object poses (from the tracker when
a rig runs), the pose of each object before its last move ("put it back") and the object the last
command was about ("it").

Bad references raise :class:`ClarificationError` (a :class:`~hardware.errors.ConfigError`, so the CLI
exits 2 and nothing moves) naming the candidates.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from hardware.errors import ConfigError
from hardware.geometry import Pose2D
from hardware.scene import Scene
from hardware.scene.schema import ObjectBase
from skills.move_goal import MoveGoal

__all__ = ["ClarificationError", "GoalSet", "SceneState"]


class ClarificationError(ConfigError):
    """The command refers to nothing, or to more than one thing, in the scene. ``candidates`` lists the
    names that could be meant (empty when nothing matched); ``phrase`` is the words in question."""

    def __init__(self, message: str, phrase: str = "", candidates: list[str] | None = None):
        super().__init__(message)
        self.phrase = phrase
        self.candidates = list(candidates or [])

    def __reduce__(self):  # rebuilt from its own arguments when it crosses a process boundary
        return (type(self), (str(self), self.phrase, self.candidates))


class GoalSet(BaseModel):
    """The goals of one command, in order, and why (one sentence per goal, or a summary)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    goals: list[MoveGoal] = Field(min_length=1)
    explanation: str = ""
    text: str = ""
    notes: list[str] = Field(default_factory=list)
    """What people should know about how the command was read (e.g. a misspelled name: "did you mean ...")."""

    def to_dict(self) -> dict[str, Any]:
        return {"goals": [g.to_dict() for g in self.goals], "explanation": self.explanation, "notes": list(self.notes)}


@dataclass
class SceneState:
    """The scene and where things are now.

    ``poses``: object name -> current pose (default: the scene file's poses); ``previous``: object name
    -> its pose before its last move; ``last_object``: the object "it" refers to."""

    scene: Scene
    poses: dict[str, Pose2D] = field(default_factory=dict)
    previous: dict[str, Pose2D] = field(default_factory=dict)
    last_object: str | None = None
    notes: list[str] = field(default_factory=list)
    """Notes grounding adds while a command is read (a spelling taken for a name); the parser reports them."""

    def __post_init__(self) -> None:
        for obj in self.scene.objects:
            self.poses.setdefault(obj.name, obj.pose2d)

    def object(self, name: str) -> ObjectBase:
        return self.scene.object(name)

    def pose(self, name: str) -> Pose2D:
        return self.poses[self.scene.object(name).name]

    def original_pose(self, name: str) -> Pose2D:
        """Where ``name`` was before its last move, else where the scene file put it."""
        obj = self.scene.object(name)
        return self.previous.get(obj.name, obj.pose2d)

    def footprint(self, name: str, pose: Pose2D | None = None):
        """Outline (K, 2) of ``name`` at ``pose`` (default: its current pose), table frame, m."""
        obj = self.scene.object(name)
        return obj.footprint(pose or self.poses[obj.name])

    def record_move(self, name: str, new_pose: Pose2D) -> None:
        """Remember that ``name`` moved to ``new_pose`` (its old pose becomes ``previous``)."""
        obj = self.scene.object(name).name
        self.previous[obj] = self.poses[obj]
        self.poses[obj] = new_pose
        self.last_object = obj

    def check_goal_names(self, goals: list[MoveGoal]) -> None:
        known = self.scene.object_names
        for g in goals:
            if g.object not in known:
                raise ClarificationError(f"unknown object {g.object!r}; objects in scene {self.scene.name!r}: "
                                         f"{', '.join(known)}", g.object, known)

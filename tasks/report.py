"""What a task reports: every move it made, what happened to every object of the scene, one truthful outcome.

:class:`TaskReport` holds the executed moves (:class:`StepResult`), the incidents (:class:`Incident`: an
object that another move disturbed or toppled) and, per object of the scene, an :class:`ObjectOutcome`:
where it started, where it ended, its goal if it had one, and its :data:`ObjectStatus`. A task succeeds
only when every goal is verified *and* every parked or disturbed object is back where it was; otherwise
it fails, and :meth:`TaskReport.summary` is the one line that names what is not where it should be.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

from hardware.geometry import Pose2D
from skills.move_goal import MoveGoal

from .moves import MoveKind

__all__ = ["Incident", "IncidentKind", "ObjectOutcome", "ObjectStatus", "StepResult", "StepStatus", "TaskReport",
           "TaskStatus"]

StepStatus = Literal["succeeded", "failed", "cancelled"]
"""How one move ended."""
TaskStatus = Literal["succeeded", "failed", "cancelled", "refused"]
"""How a task ended; ``refused``: no plan was found before anything moved (the task could not be done)."""
ObjectStatus = Literal["placed", "restored", "disturbed", "toppled", "untouched", "failed"]
"""Per object at the end: at its goal; moved out of the way (parked or knocked) and put back; knocked and
not put back; toppled over (pushing cannot stand it up); never moved; had a goal and is not there."""
IncidentKind = Literal["disturbed", "toppled"]


def _xyd(p: Pose2D) -> dict[str, float]:
    return {"x": round(p.x, 4), "y": round(p.y, 4), "yaw_deg": round(math.degrees(p.yaw), 2)}


@dataclass
class StepResult:
    """One executed move: the object, where it was sent, whether it got there, errors (m, deg), time (s)."""

    object: str
    kind: MoveKind
    target: Pose2D
    success: bool
    pos_err_m: float
    yaw_err_deg: float
    time_s: float
    attempt: int
    status: StepStatus
    message: str = ""
    skill: str = ""
    """The registered name of the skill that ran the move."""
    object_toppled: bool = False
    """The skill saw its object topple (its result's ``reason`` is :data:`skills.base.TOPPLED_REASON`)."""
    crowded: bool = False
    """The skill left its object alone because its hand had no room beside a neighbour (its result's
    ``reason`` is :data:`skills.base.CROWDED_REASON`)."""
    crowded_by: tuple[str, ...] = ()
    """Those neighbours (the result's ``metrics["crowded_by"]``)."""

    @property
    def label(self) -> str:
        """How people refer to the move: ``'place book'``, ``'park mouse'``."""
        return f"{self.kind} {self.object}"

    def to_dict(self) -> dict[str, Any]:
        return {"object": self.object, "kind": self.kind, "success": self.success,
                "pos_err_m": round(self.pos_err_m, 4), "yaw_err_deg": round(self.yaw_err_deg, 2),
                "time_s": round(self.time_s, 3), "attempt": self.attempt, "status": self.status,
                "target": _xyd(self.target), "message": self.message, "skill": self.skill,
                **({"crowded_by": list(self.crowded_by)} if self.crowded else {})}


@dataclass(frozen=True)
class Incident:
    """``object`` was disturbed (moved ``moved_m``, turned ``turned_deg``) or toppled during the move ``by``."""

    object: str
    kind: IncidentKind
    by: str
    moved_m: float
    turned_deg: float
    tilt_deg: float

    @property
    def message(self) -> str:
        if self.kind == "toppled":
            return f"{self.object} toppled during '{self.by}'; pushing cannot stand it up"
        return (f"{self.object} was moved {self.moved_m * 100:.1f} cm and turned {self.turned_deg:.0f} deg "
                f"during '{self.by}'")

    def to_dict(self) -> dict[str, Any]:
        return {"object": self.object, "kind": self.kind, "by": self.by, "moved_m": round(self.moved_m, 4),
                "turned_deg": round(self.turned_deg, 1), "tilt_deg": round(self.tilt_deg, 1), "message": self.message}


@dataclass
class ObjectOutcome:
    """One object of the scene at the end of a task: start and final pose (m, rad), its goal, its status."""

    start: Pose2D
    final: Pose2D
    status: ObjectStatus
    goal: MoveGoal | None = None
    note: str = ""
    """Why, for people (e.g. how far from its goal, which move disturbed it)."""

    @property
    def moved(self) -> bool:
        return self.status != "untouched"

    def to_dict(self) -> dict[str, Any]:
        return {"start": _xyd(self.start), "final": _xyd(self.final), "status": self.status,
                "goal": None if self.goal is None else _xyd(self.goal.pose), "note": self.note}


@dataclass
class TaskReport:
    """The outcome of a task: its goals, every move, every object, and whether it succeeded."""

    goals: list[MoveGoal]
    results: list[StepResult] = field(default_factory=list)
    success: bool = False
    status: TaskStatus = "failed"
    message: str = ""
    """One line: what is not where it should be (or that everything is)."""
    final: dict[str, dict[str, Any]] = field(default_factory=dict)
    """Per goal object: the final position error (m) and yaw error (deg) against its last goal."""
    skill: str = ""
    """The registered name of the skill that moved the objects."""
    objects: dict[str, ObjectOutcome] = field(default_factory=dict)
    """Every object of the scene: start and final pose, goal, status."""
    incidents: list[Incident] = field(default_factory=list)

    def summary(self) -> str:
        """What is not where it should be, in one line; or that every goal was reached and nothing else moved."""
        wrong = []
        for name, o in self.objects.items():
            if o.status in ("failed", "disturbed", "toppled"):
                wrong.append(f"{name} {o.note}" if o.note else f"{name} {o.status}")
        if not wrong:
            restored = [n for n, o in self.objects.items() if o.status == "restored"]
            tail = f"; {', '.join(restored)} put back where {'it was' if len(restored) == 1 else 'they were'}" \
                if restored else ""
            return f"every goal reached{tail}"
        return "; ".join(wrong)

    def to_dict(self) -> dict[str, Any]:
        return {"goals": [g.to_dict() for g in self.goals], "results": [r.to_dict() for r in self.results],
                "success": self.success, "status": self.status, "message": self.message, "final": self.final,
                "skill": self.skill, "objects": {n: o.to_dict() for n, o in self.objects.items()},
                "incidents": [i.to_dict() for i in self.incidents]}

"""The skill contract: validated goals, ``run(rig, goal, events) -> SkillResult``, cancellation, progress
events, composition (:meth:`SkillContext.run_skill`) and a registry that installed packages extend
through entry points (:mod:`skills.plugins`, group ``dexmove.skills``).

A skill is a task-level primitive executed on a :class:`hardware.rig.Rig` (simulated or real: the skill
cannot tell). Writing a new one takes a few lines::

    from skills import Skill, SkillResult, register_skill

    @register_skill("nudge")
    class Nudge(Skill[MoveGoal]):
        goal_type = MoveGoal

        def execute(self, rig, goal, ctx):
            ctx.phase("push")
            ...
            return SkillResult(success=True, message="nudged")

:meth:`Skill.run` is the one entry point; it validates the goal against the rig *before anything
moves* (:meth:`Skill.check_goal`), emits the ``start``/``done`` events, turns a cancellation into a
clean ``cancelled`` result with the robot stopped, and reports expected failures (devices, safety,
stale sensors) as a failed result instead of an exception. Bugs still raise.

**Composition.** Inside ``execute`` a skill runs another as one of its steps with
``ctx.run_skill(skill_or_name, goal)``, which returns the sub-skill's :class:`SkillResult`. The sub-skill
runs on the same rig with the caller's cancel token; its events reach the caller's event sink with the
caller's name in front (``SkillEvent.skill == "nudge_sideways/move_object_to_pose"``; nested deeper,
``"a/b/c"``). A cancellation during the sub-skill stops the robot there and raises :class:`Cancelled` in
the caller, whose run then ends ``cancelled`` too; a sub-skill that failed (a device or safety fault
latches the rig's stop) returns its failed result for the caller to judge.
"""

from __future__ import annotations

import abc
import dataclasses
import importlib
import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar, Generic, Literal, TypeVar, cast

from pydantic import BaseModel, ConfigDict, ValidationError

from hardware.errors import ConfigError, DeviceError, RegistryError
from hardware.rig import Rig

from .plugins import SKILL_GROUP, entry_point_names, find_plugin, load_all, load_plugin

logger = logging.getLogger(__name__)

__all__ = [
    "PHASES",
    "CancelToken",
    "Cancelled",
    "EventSink",
    "Skill",
    "SkillContext",
    "SkillEvent",
    "SkillGoal",
    "SkillResult",
    "Phase",
    "SkillEventKind",
    "SkillStatus",
    "TOPPLED_REASON",
    "CROWDED_REASON",
    "BUILTIN_SKILLS",
    "available_skills",
    "get_skill",
    "load_skill_plugins",
    "skill_class",
    "register_skill",
]


class SkillGoal(BaseModel):
    """Base of every skill's goal: a frozen pydantic model, validated at construction."""

    model_config = ConfigDict(frozen=True, extra="forbid")


G = TypeVar("G", bound=SkillGoal)

SkillEventKind = Literal["start", "phase", "step", "info", "warning", "done"]
"""``start``; ``phase`` (``data["phase"]`` names the new phase); ``step`` (per-control-step telemetry);
``info`` and ``warning`` (``data["message"]`` says what, for people); ``done`` (``data["result"]``)."""
SkillStatus = Literal["succeeded", "failed", "cancelled", "rejected"]
"""How a skill run ended: ``rejected`` means the goal was refused before anything moved."""
Phase = Literal["perceive", "contact", "push", "verify"]
"""The phases a skill reports (a user interface shows the current one)."""
PHASES: tuple[str, ...] = ("perceive", "contact", "push", "verify")


@dataclass(frozen=True)
class SkillEvent:
    """A progress event for user interfaces (:data:`SkillEventKind`). ``skill`` is the skill that emitted
    it; an event of a sub-skill carries the path from the outermost skill (``"nudge_sideways/
    move_object_to_pose"``, :meth:`SkillContext.run_skill`)."""

    skill: str
    kind: SkillEventKind
    time_s: float
    data: dict[str, Any] = field(default_factory=dict)

    @property
    def path(self) -> tuple[str, ...]:
        """The skills from the outermost to the one that emitted the event."""
        return tuple(self.skill.split("/"))


EventSink = Callable[[SkillEvent], None]


class Cancelled(Exception):
    """Raised inside a skill by :meth:`SkillContext.check` once cancellation was requested."""


class CancelToken:
    """Thread-safe cancellation flag: a UI thread calls :meth:`cancel`; the skill polls it every step."""

    def __init__(self) -> None:
        self._event = threading.Event()
        self.reason = ""

    def cancel(self, reason: str = "cancelled by user") -> None:
        self.reason = reason
        self._event.set()

    @property
    def cancelled(self) -> bool:
        return self._event.is_set()


TOPPLED_REASON = "toppled"
"""``SkillResult.metrics["reason"]`` of a run that ended because its object toppled (a move skill's contract:
the task layer takes such an object out of the plan)."""
CROWDED_REASON = "crowded"
"""``SkillResult.metrics["reason"]`` of a run that ended before it touched its object, or as it came back to
it, because its hand cannot work the object without coming close to a neighbour it could knock over (a
move skill's contract: the task layer hands the move to a skill with a smaller footprint, when it has one,
and plans the object's moves away from the neighbours named in ``metrics["crowded_by"]``)."""


@dataclass
class SkillResult:
    """The outcome of one skill run. ``metrics`` holds skill-specific figures (errors, times) and, for a
    failed move, ``reason`` (:data:`TOPPLED_REASON` when the object toppled)."""

    success: bool
    message: str = ""
    status: SkillStatus | None = None
    """Set by :meth:`Skill.run` from ``success`` unless the skill sets it."""
    metrics: dict[str, Any] = field(default_factory=dict)
    duration_s: float = 0.0
    """Clock time of the run (simulated time in sim)."""

    def to_dict(self) -> dict[str, Any]:
        return {"success": self.success, "status": self.status, "message": self.message,
                "duration_s": self.duration_s, **self.metrics}


class SkillContext:
    """What a running skill uses besides the rig: events, cancellation, its clock."""

    def __init__(self, skill: str, rig: Rig, events: EventSink | None, cancel: CancelToken | None):
        self.skill = skill
        self.rig = rig
        self._events = events
        self.cancel_token = cancel or CancelToken()
        self.current_phase = ""

    def emit(self, kind: SkillEventKind, **data: Any) -> None:
        if self._events is not None:
            self._events(SkillEvent(self.skill, kind, self.rig.clock.now(), data))

    def phase(self, name: Phase, **data: Any) -> None:
        """Enter a new phase (:data:`Phase`)."""
        if name != self.current_phase:
            logger.debug("%s: phase %s at t=%.2f s", self.skill, name, self.rig.clock.now())
        self.current_phase = name
        self.emit("phase", phase=name, **data)

    def step(self, **telemetry: Any) -> None:
        """Per-control-step telemetry; also the cancellation point."""
        self.check()
        self.emit("step", phase=self.current_phase, **telemetry)

    def check(self) -> None:
        """Raise :class:`Cancelled` if cancellation was requested."""
        if self.cancel_token.cancelled:
            raise Cancelled(self.cancel_token.reason)

    def run_skill(self, skill: Skill | str, goal: SkillGoal | dict[str, Any], **options: Any) -> SkillResult:
        """Run ``skill`` (an instance, or a registered name built with ``options``) on this rig as a step of
        the running skill, and return its result. Its events are forwarded with this skill's name in front;
        it shares the cancel token: a cancellation raises :class:`Cancelled` here once it has stopped. A bad
        ``goal`` raises ConfigError before the sub-skill moves (see :meth:`Skill.run`)."""
        if not isinstance(skill, str) and options:
            raise ConfigError(f"skill {self.skill!r}: run_skill takes options only with a skill name, not with "
                              f"an instance of {type(skill).__name__}")
        sub = get_skill(skill, **options) if isinstance(skill, str) else skill
        self.check()
        sink = self._forward if self._events is not None else None
        result = sub.run(self.rig, goal, events=sink, cancel=self.cancel_token)
        if result.status == "cancelled":
            raise Cancelled(self.cancel_token.reason or result.message)
        return result

    def _forward(self, event: SkillEvent) -> None:
        """A sub-skill's event, re-labelled with this skill's name in front, to this skill's sink."""
        if self._events is not None:
            self._events(dataclasses.replace(event, skill=f"{self.skill}/{event.skill}"))


class Skill(abc.ABC, Generic[G]):
    """A task-level primitive. Subclasses set ``goal_type`` and implement :meth:`execute`; they may
    override :meth:`check_goal` to reject goals that this rig cannot do (unknown object, out of reach)."""

    name: ClassVar[str] = ""
    goal_type: ClassVar[type[SkillGoal]] = SkillGoal

    def parse_goal(self, goal: G | dict[str, Any]) -> G:
        """A goal instance from a goal or a plain mapping; ConfigError naming the bad field otherwise."""
        if isinstance(goal, self.goal_type):
            return cast(G, goal)
        if isinstance(goal, BaseModel):
            goal = goal.model_dump()
        try:
            return cast(G, self.goal_type.model_validate(goal))
        except ValidationError as e:
            problems = "; ".join(f"{'.'.join(map(str, err['loc'])) or 'goal'}: {err['msg']}" for err in e.errors())
            raise ConfigError(f"skill {self.name!r}: invalid goal ({problems})") from None

    def check_goal(self, rig: Rig, goal: G) -> None:
        """Raise ConfigError if ``goal`` cannot be attempted on ``rig``. Called before any motion."""

    @abc.abstractmethod
    def execute(self, rig: Rig, goal: G, ctx: SkillContext) -> SkillResult:
        """Do the work. Call ``ctx.step(...)`` every control step (it raises :class:`Cancelled`)."""

    def run(self, rig: Rig, goal: G | dict[str, Any], events: EventSink | None = None,
            cancel: CancelToken | None = None) -> SkillResult:
        """Validate, execute and report. Bad goals raise ConfigError before anything moves; device and
        safety failures and cancellation return a failed result with the robot stopped."""
        g = self.parse_goal(goal)
        self.check_goal(rig, g)
        ctx = SkillContext(self.name, rig, events, cancel)
        t0 = rig.clock.now()
        wall0 = time.perf_counter()
        logger.info("%s: start, goal %s", self.name, g.model_dump())
        ctx.emit("start", goal=g.model_dump())
        try:
            result = self.execute(rig, g, ctx)
            result.status = result.status or ("succeeded" if result.success else "failed")
        except Cancelled as e:
            rig.stop(f"skill {self.name!r} cancelled: {e}")
            result = SkillResult(False, f"cancelled: {e}", status="cancelled")
        except DeviceError as e:  # safety, stale sensors, device faults
            rig.stop(f"skill {self.name!r} failed: {e}")
            result = SkillResult(False, f"{type(e).__name__}: {e}", status="failed")
        result.duration_s = rig.clock.now() - t0
        result.metrics.setdefault("wall_s", time.perf_counter() - wall0)
        logger.info("%s: %s in %.1f s (%.1f s wall) - %s", self.name, result.status, result.duration_s,
                    result.metrics["wall_s"], result.message)
        ctx.emit("done", result=result.to_dict())
        return result


BUILTIN_SKILLS: dict[str, str] = {"move_object_to_pose": "skills.dexmove", "single_contact_push": "skills.single_contact_push"}
"""The built-in skills: name -> the module that registers it, imported when the skill is first asked for (so
``import skills`` does not load the networks' and the hand model's dependencies). Other packages add skills
through the ``dexmove.skills`` entry points (:mod:`skills.plugins`)."""
_REGISTRY: dict[str, type[Skill]] = {}


def register_skill(name: str) -> Callable[[type[Skill]], type[Skill]]:
    """Class decorator: register a skill under ``name`` (unique)."""

    def deco(cls: type[Skill]) -> type[Skill]:
        if name in _REGISTRY and _REGISTRY[name] is not cls:
            raise RegistryError(f"a skill named {name!r} is already registered ({_REGISTRY[name].__qualname__})")
        cls.name = name
        _REGISTRY[name] = cls
        return cls

    return deco


def get_skill(name: str, **options: Any) -> Skill:
    """An instance of the skill ``name``; RegistryError listing the known skills otherwise."""
    return skill_class(name)(**options)


def skill_class(name: str) -> type[Skill]:
    """The class of the skill ``name``: registered, built in (imported on first use) or from an installed
    plugin (its entry point loaded on first use; :class:`~skills.plugins.PluginError` if it is broken)."""
    if name not in _REGISTRY and name in BUILTIN_SKILLS:
        importlib.import_module(BUILTIN_SKILLS[name])
    if name not in _REGISTRY:
        plugin = find_plugin(SKILL_GROUP, name)
        if plugin is not None:
            load_plugin(plugin, "skill", Skill, _register, _registered)
    if name not in _REGISTRY:
        raise RegistryError(f"unknown skill {name!r}; registered skills: {available_skills()}")
    return _REGISTRY[name]


def available_skills() -> list[str]:
    """Registered, built-in and installed plugin skills (plugins are listed without being imported)."""
    return sorted(set(_REGISTRY) | set(BUILTIN_SKILLS) | set(entry_point_names(SKILL_GROUP)))


def load_skill_plugins() -> dict[str, str]:
    """Import every installed skill plugin now; ``{name: problem}`` for those that cannot be used."""
    return load_all(SKILL_GROUP, "skill", Skill, _register, _registered, set(BUILTIN_SKILLS))


def _register(name: str, cls: type[Skill]) -> None:
    register_skill(name)(cls)


def _registered(name: str) -> bool:
    return name in _REGISTRY

"""Watching a run without taking part in it: observers of the events and of the clock.

A run is watched through two hooks that exist anyway, so nothing in the tasks or skills knows it is
being recorded:

* **events** - the :class:`~tasks.executor.TaskEvent`\\ s of a task (``run``, ``tidy``, the dry run) or the
  :class:`~skills.SkillEvent`\\ s of one skill run (an evaluation trial): :meth:`Watch.task_event` and
  :meth:`Watch.skill_event` are the callbacks to pass;
* **time** - :class:`ObservedClock` wraps the rig's clock: after every ``sleep`` (the skills' 30 Hz steps,
  settling, the executor's waits) each observer's :meth:`RunObserver.on_tick` sees the new time. The sleep
  itself is passed on whole, so the run advances exactly as it would unwatched.

:class:`RunState` is what the observers share: the targets (from the plan or the skill's goal), the object
being moved, the phase and the last step's forces.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from hardware.allegro import NUM_FINGERS
from hardware.geometry import Pose2D
from hardware.interfaces import Clock
from hardware.rig import Rig

if TYPE_CHECKING:  # the observers read events; they need no task or skill machinery to import
    from skills import SkillEvent
    from tasks.executor import TaskEvent

__all__ = ["ObservedClock", "RunObserver", "RunState", "Watch"]


@dataclass
class RunState:
    """What a watched run is doing, from its events (table frame, m, rad)."""

    targets: dict[str, Pose2D] = field(default_factory=dict)
    """Object -> where it is to go (the plan's moves, or the skill's goal)."""
    active: str | None = None
    """The object being moved now."""
    phase: str = ""
    """The skill's current phase (perceive, contact, push, verify), '' between skills."""
    force_mm: np.ndarray = field(default_factory=lambda: np.zeros(NUM_FINGERS))
    """(4,) the measured indentation G per finger at the last step (mm)."""
    planned_force_mm: np.ndarray | None = None
    """(4,) the planned G of the step being executed (mm), None when the skill plans none."""
    in_contact: np.ndarray = field(default_factory=lambda: np.zeros(NUM_FINGERS, bool))
    message: str = ""
    """The last info or warning for people."""

    def update_task(self, e: TaskEvent) -> None:
        d = e.data
        if e.kind == "plan":
            for m in d.get("moves", []):
                self.targets[m["object"]] = Pose2D(m["x"], m["y"], np.radians(m["yaw_deg"]))
        elif e.kind == "step_start":
            self.active = d.get("object")
            goal = d.get("goal")
            if goal is not None and self.active is not None:
                self.targets[self.active] = goal.pose

    def update_skill(self, e: SkillEvent) -> None:
        d = e.data
        if e.kind == "start" and "goal" in d:
            g = d["goal"]
            if {"object", "x", "y"} <= set(g):
                self.active = g["object"]
                self.targets.setdefault(g["object"], Pose2D(g["x"], g["y"], g.get("yaw", 0.0)))
        elif e.kind == "phase":
            self.phase = d["phase"]
        elif e.kind == "step":
            if "force_mm" in d:
                self.force_mm = np.asarray(d["force_mm"], float)
            if "in_contact" in d:
                self.in_contact = np.asarray(d["in_contact"], bool)
            planned = d.get("planned_force_mm")
            self.planned_force_mm = None if planned is None else np.asarray(planned, float)
        elif e.kind in ("info", "warning") and d.get("message"):
            self.message = str(d["message"])
        elif e.kind == "done":
            self.phase = ""
            self.planned_force_mm = None


class RunObserver:
    """Base of the things that watch a run (a video, a rerun recording). Every hook is optional."""

    def on_task(self, e: TaskEvent, state: RunState) -> None:
        """A task event (``state`` already updated by it)."""

    def on_skill(self, e: SkillEvent, state: RunState) -> None:
        """A skill event (``state`` already updated by it)."""

    def on_tick(self, now_s: float, state: RunState) -> None:
        """Time passed: the clock reads ``now_s`` (s)."""

    def close(self) -> None:
        """Finish the outputs (called once, also when the run failed)."""


class ObservedClock(Clock):
    """``clock``, with ``on_tick`` called after every sleep (the sleep itself is never split or changed)."""

    def __init__(self, clock: Clock, on_tick):
        self.clock, self._on_tick = clock, on_tick

    def now(self) -> float:
        return self.clock.now()

    def sleep(self, duration_s: float) -> None:
        self.clock.sleep(duration_s)
        self._on_tick(self.clock.now())


class Watch:
    """Observers of one run, fed from its events and its clock (see the module docstring).

    ``with watch.attached(rig):`` puts the observed clock on the rig for the block (and the first frame
    is taken); pass :meth:`task_event` (or :meth:`skill_event`) as the run's event callback. ``forward``
    also receives every task event (e.g. the CLI's printer)."""

    def __init__(self, observers: Sequence[RunObserver] = (), forward=None):
        self.observers = list(observers)
        self.state = RunState()
        self.forward = forward

    def task_event(self, e: TaskEvent) -> None:
        self.state.update_task(e)
        for o in self.observers:
            o.on_task(e, self.state)
        if e.kind == "skill" and e.skill_event is not None:
            self.skill_event(e.skill_event)
        if self.forward is not None:
            self.forward(e)

    def skill_event(self, e: SkillEvent) -> None:
        self.state.update_skill(e)
        for o in self.observers:
            o.on_skill(e, self.state)

    def tick(self, now_s: float) -> None:
        for o in self.observers:
            o.on_tick(now_s, self.state)

    @contextmanager
    def attached(self, rig: Rig) -> Iterator[Rig]:
        """The rig with its clock observed for the block; the observers are closed at the end."""
        original = rig.clock
        rig.clock = ObservedClock(original, self.tick) if self.observers else original
        try:
            if self.observers:
                self.tick(original.now())
            yield rig
        finally:
            rig.clock = original
            self.close()

    def close(self) -> None:
        errors: list[BaseException] = []
        for o in self.observers:
            try:
                o.close()
            except Exception as exc:  # noqa: BLE001 - close the others, then raise the first
                errors.append(exc)
        self.observers = []
        if errors:
            raise errors[0]

    def __bool__(self) -> bool:
        return bool(self.observers)


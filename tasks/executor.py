"""The long-horizon executor: run a task's moves with a skill, watch every object, retry, re-plan, report.

:class:`TaskExecutor` takes goals (from a parser, a sorting rule or a layout) and runs them in *stages*:
consecutive goals for different objects form one stage, whose order the planner (:mod:`tasks.planner`)
chooses so nothing is pushed through anything else (routing around, or parking what is in the way and
putting it back afterwards); a goal for an object already in the stage starts a new one. Every step:

1. **watch** - every object's tracked pose and tilt; objects that moved although nobody pushed them
   (drift) are reported with a ``replan`` event, and the plan is made afresh from the tracked poses;
2. **plan** - the next move of the plan, which is followed while the world is as it predicted (the move
   succeeded, nothing drifted or was disturbed, the next corridor is still clear); otherwise the plan is
   made afresh from the tracked poses (:func:`tasks.planner.plan_all`);
3. **move** - the skill runs the move (``skill.run(rig, goal, events, cancel)``);
4. **check** - the moved object against its target (the success rule of paper Sec. 5.1, relative to
   where the goal started; yaw free for upright cylinders), and **every other object** against its pose
   before the move: one moved more than ``disturbed_m`` or turned more than ``disturbed_deg`` is reported
   by name with the move that did it (an :class:`~tasks.report.Incident`) and is put back where it was
   (or, with a target of its own, re-planned); one tilted past ``toppled_deg`` or lost right after the
   move has **toppled** - reported, taken out of the plan, never retried.

A move is retried up to ``max_attempts`` times, and not again after ``max_no_progress`` attempts that
brought the object no closer; one the skill left alone for want of room for its hand beside a neighbour
that could tip (``crowded``) goes to ``tall_skill``, uncounted. An object called toppled only because it
was lost right after a move is back in the plan once the tracker sees it again upright. A task succeeds only when every goal is verified and every parked or
disturbed object is back (:class:`~tasks.report.TaskReport`); a task for which no plan exists is
``refused`` before anything moves. :class:`TaskEvent`\\ s let a UI follow along; a
:class:`~skills.CancelToken` stops the run at once (the skill stops the robot).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

from hardware.control import CONTROL_PERIOD_S
from hardware.errors import ConfigError
from hardware.geometry import Pose2D
from hardware.rig import Rig
from skills import (
    CROWDED_REASON,
    TOPPLED_REASON,
    Cancelled,
    CancelToken,
    Skill,
    SkillContext,
    SkillEvent,
    SkillResult,
)
from skills.motion import UNCOVER_M, lift_wrist, step_aside
from skills.move_goal import MoveGoal, SuccessRule, is_success, tolerance
from skills.tipping import TipModel

from .goals import SceneState
from .planner import (
    Move,
    PlannerConfig,
    PlanningError,
    eased_home,
    is_done,
    move_is_clear,
    plan_all,
    yaw_symmetric,
)
from .report import Incident, ObjectOutcome, StepResult, StepStatus, TaskReport
from .skill_choice import choose_skill, make_skill

__all__ = ["ExecutorConfig", "StepResult", "TaskEvent", "TaskExecutor", "TaskReport"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class ExecutorConfig:
    skill: str | None = None
    """Skill name; None: :data:`tasks.skill_choice.DEFAULT_SKILL` or its fallback."""
    skill_options: dict[str, Any] = field(default_factory=dict)
    max_attempts: int = 3
    """Failed moves allowed per object and stage before it is given up (retries are bounded)."""
    max_no_progress: int = 2
    """Failed attempts that brought the object no closer to its target (by ``progress_fraction``) after which
    it is not retried: what cannot work is not tried again."""
    progress_fraction: float = 0.25
    drift_m: float = 0.01
    """An object not being moved that shifts more than this (m) or ``drift_rad`` counts as drifted."""
    drift_rad: float = math.radians(3.0)
    disturbed_m: float = 0.02
    """An object another move shifted more than this (m) or turned more than ``disturbed_deg`` is disturbed:
    reported, and put back where it was."""
    disturbed_deg: float = 10.0
    restore_fraction: float = 0.5
    """An object put back where it was must end within this fraction of ``disturbed_m`` and
    ``disturbed_deg`` of it (else the move is retried): the tracker errs by millimetres, and an object back
    just inside the thresholds as tracked may be outside them in truth."""
    toppled_deg: float = 30.0
    """An object tilted more than this (deg) after a move has toppled."""
    look_aside_m: float = UNCOVER_M
    """After a move that leaves an object unseen, the hand lifts (``look_lift_m``), moves this far aside
    from it and looks again
    (:meth:`TaskExecutor.look`); still unseen, it has toppled (or left the table)."""
    look_lift_m: float = 0.08
    """... first lifting the hand this far (m), clear of the objects."""
    look_wait_s: float = 0.5
    """How long the tracker gets to see such an object again once the hand is aside."""
    hidden_look_s: float = 2.0
    """Before a stage ends, objects still lost since a move are looked for once more this long (s), with the
    hand aside: one seen again upright had only been hidden (a neighbour parked beside it can hide its
    markers from the cameras the hand leaves free) and is planned again."""
    success_rule: SuccessRule = "paper"
    park_tolerance_m: float = 0.03
    """A park or via move only needs to end this close (m) to its spot."""
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    tall_skill: str | None = "single_contact_push"
    """Skill for objects that tip easily (:func:`pushed_low`: tall ones, and stacks whose centre of mass sits
    near an edge) when no ``skill`` is named; None: the task's skill moves every object. The pusher pushes
    with one fingertip near the table, in directions that keep them upright; DexMove's learned contacts
    tip tall cans and LEGO stacks over (random desks: ``docs/tasks.md``)."""


TALL_RATIO = 1.3
"""An object whose height exceeds this times the narrowest width of its footprint is tall (it tips easily)."""
TIPPY_FRACTION = 0.5
"""An object a sliding push below this fraction of its height can tip over is tippy (:func:`is_tippy`)."""


def is_tall(obj: Any) -> bool:
    """Whether a scene object is tall (:data:`TALL_RATIO`)."""
    lo, hi = obj.local_bounds()
    width = float(min(hi[0] - lo[0], hi[1] - lo[1]))
    return float(hi[2] - lo[2]) > TALL_RATIO * width


def is_tippy(obj: Any) -> bool:
    """Whether a push in the lower :data:`TIPPY_FRACTION` of the object's height can tip it over
    (:meth:`skills.tipping.TipModel.tip_height_m`: a LEGO stack over the edge of its bottom brick)."""
    lo, hi = obj.local_bounds()
    return TipModel(obj, 0.0).tip_height_m() < TIPPY_FRACTION * float(hi[2] - lo[2])


def pushed_low(obj: Any) -> bool:
    """Whether ``ExecutorConfig.tall_skill`` moves the object: it is tall or tippy."""
    return is_tall(obj) or is_tippy(obj)


TaskEventKind = Literal["plan", "step_start", "skill", "step_done", "replan", "info", "done"]
"""``plan`` (the ordered moves), ``step_start`` / ``step_done`` (one move), ``skill`` (the skill's own event in
``skill_event``), ``replan`` (objects drifted), ``info`` (``data["message"]`` for people), ``done``."""


@dataclass(frozen=True)
class TaskEvent:
    """A progress event (:data:`TaskEventKind`). ``step``: the step index (from 0) where it applies."""

    kind: TaskEventKind
    time_s: float
    data: dict[str, Any] = field(default_factory=dict)
    step: int | None = None
    skill_event: SkillEvent | None = None


@dataclass(frozen=True)
class Seen:
    """One object as the tracker sees it: planar pose (m, rad), tilt of its z axis (deg), lost or not."""

    pose: Pose2D
    tilt_deg: float
    lost: bool


def stages(goals: list[MoveGoal]) -> list[dict[str, MoveGoal]]:
    """Consecutive goals for distinct objects, grouped (object -> goal)."""
    out: list[dict[str, MoveGoal]] = []
    for g in goals:
        if not out or g.object in out[-1]:
            out.append({})
        out[-1][g.object] = g
    return out


@dataclass
class _Watch:
    """What the executor keeps across the stages of one task."""

    start: dict[str, Seen]
    toppled: dict[str, str] = field(default_factory=dict)
    """Object -> the move during which it toppled."""
    restores: set[str] = field(default_factory=set)
    """Objects without a goal that were parked or disturbed: they must be back where they started."""
    disturbed_by: dict[str, str] = field(default_factory=dict)
    hidden: dict[str, tuple[Pose2D, str]] = field(default_factory=dict)
    """Objects called toppled only because the tracker lost them right after a move: their pose before that
    move and the move. One seen again upright had only been hidden (by the hand, a neighbour) and is back."""
    looked_for: set[str] = field(default_factory=set)
    """Hidden objects the executor has looked for once already (:meth:`TaskExecutor._look_for_hidden`)."""
    crowded: set[str] = field(default_factory=set)
    """Objects the task's skill left alone for want of room for its hand: ``tall_skill`` moves them from then
    on."""
    apart: dict[str, set[str]] = field(default_factory=dict)
    """Object -> the neighbours a skill found no room for its hand beside: the planner keeps the object's
    moves ``PlannerConfig.apart_m`` from them (parking them, or going round)."""


class TaskExecutor:
    """Runs goals on a rig with a skill; see the module docstring. ``events``: a callback for TaskEvents."""

    def __init__(self, rig: Rig, config: ExecutorConfig | None = None,
                 events: Callable[[TaskEvent], None] | None = None, cancel: CancelToken | None = None,
                 skill: Skill | None = None):
        if rig.scene is None:
            raise ConfigError("the task executor needs a rig with a scene (Rig.scene) to plan moves")
        self.rig = rig
        self.scene = rig.scene
        self.config = config or ExecutorConfig()
        if self.config.max_attempts < 1:
            raise ConfigError(f"ExecutorConfig.max_attempts must be >= 1, got {self.config.max_attempts}")
        self._events = events
        self.cancel = cancel or CancelToken()
        self._skill = skill
        self.skill_warning: str | None = None
        """Why the skill is not the default one (its checkpoints are not installed), for people; None."""
        self.previous: dict[str, Pose2D] = {}
        self.last_object: str | None = None
        self._watch: _Watch | None = None
        self._goal_objects: set[str] = set()
        self._halt_note = ""
        """Why the last task ended with the robot stopped ("" when it did not)."""
        self._tall: Skill | None = None

    # ------------------------------------------------------------------ state
    @property
    def skill(self) -> Skill:
        if self._skill is None:
            choice = choose_skill(self.config.skill, **self.config.skill_options)
            self._skill, self.skill_warning = choice.skill, choice.warning
        return self._skill

    def _skill_for(self, name: str) -> Skill:
        """The skill that moves ``name``: ``config.tall_skill`` when set for an object :func:`pushed_low` or one
        the task's skill found no room for its hand beside (``crowded``), else the task's."""
        if self.config.skill or self.config.tall_skill is None:
            return self.skill
        crowded = self._watch is not None and name in self._watch.crowded
        if not crowded and not pushed_low(self.scene.object(name)):
            return self.skill
        if self._tall is None:
            self._tall = make_skill(self.config.tall_skill)
        return self._tall

    def seen(self) -> dict[str, Seen]:
        """Every scene object as the tracker sees it now; one it has never seen (no last pose) stands where
        the scene file puts it, lost."""
        frame = self.rig.tracker.read()
        out = {}
        for n in self.scene.object_names:
            obj = frame[n]
            if obj.lost and not math.isfinite(obj.last_seen_s):
                out[n] = Seen(self.scene.object(n).pose2d, 0.0, True)
                continue
            out[n] = Seen(obj.pose2d, math.degrees(obj.pose.tilt), bool(obj.lost))
        return out

    def look(self) -> dict[str, Seen]:
        """Every scene object as the tracker sees it after a move: when one the watch still counts (not
        toppled) is lost, the hand moves aside from it (a lifted hand can hide a marker from every camera)
        and the tracker gets ``look_wait_s`` to see it again."""
        seen = self.seen()
        toppled = self._watch.toppled if self._watch is not None else {}
        lost = [n for n, s in seen.items() if s.lost and n not in toppled]
        if not lost or self.cancel.cancelled:
            return seen
        self._look_aside(lost, seen, self.config.look_wait_s)
        return self.seen()

    def _look_aside(self, lost: list[str], seen: dict[str, Seen], wait_s: float) -> bool:
        """Lift the hand (``look_lift_m``, clear of the objects before moving sideways), move it
        ``look_aside_m`` aside from the first of ``lost`` and give the tracker up to ``wait_s`` to see them
        all; False when the task was cancelled meanwhile."""
        ctx = SkillContext("look", self.rig, None, self.cancel)
        try:
            lift_wrist(self.rig, ctx, self.config.look_lift_m)
            step_aside(self.rig, ctx, seen[lost[0]].pose.xy, self.config.look_aside_m)
            t_end = self.rig.clock.now() + wait_s
            while any(seen[n].lost for n in lost) and self.rig.clock.now() < t_end:
                self.rig.clock.sleep(CONTROL_PERIOD_S)
                ctx.step()
                seen = self.seen()
        except Cancelled:
            return False
        return True

    def poses(self) -> dict[str, Pose2D]:
        """Tracked planar poses of every scene object (m, rad)."""
        return {n: s.pose for n, s in self.seen().items()}

    def scene_state(self) -> SceneState:
        """What a parser should ground the next command against: tracked poses and this session's history."""
        return SceneState(self.scene, self.poses(), dict(self.previous), self.last_object)

    def emit(self, kind: TaskEventKind, step: int | None = None, skill_event: SkillEvent | None = None,
             **data: Any) -> None:
        if self._events is not None:
            self._events(TaskEvent(kind, self.rig.clock.now(), data, step, skill_event))

    def plan(self, goals: list[MoveGoal]) -> list[Move]:
        """The whole plan from the tracked poses, assuming each move lands exactly (nothing moves)."""
        poses = self.poses()
        moves: list[Move] = []
        for stage in stages(goals):
            stage_moves = plan_all(self.scene, poses, {n: g.pose for n, g in stage.items()}, self.config.planner)
            for m in stage_moves:
                poses[m.object] = m.target
            moves += stage_moves
        return moves

    # ------------------------------------------------------------------ run
    def run(self, goals: list[MoveGoal]) -> TaskReport:
        """Execute ``goals`` (see the module docstring); returns the report, never raises for a failed move.
        A task with no plan before anything moved is returned ``refused``."""
        if not goals:
            raise ConfigError("nothing to do: no goals")
        goals = [self._with_symmetry(g) for g in goals]
        self._goal_objects = {g.object for g in goals}
        self._halt_note = ""
        report = TaskReport(list(goals))
        self._watch = _Watch(self.seen())
        wall0 = time.perf_counter()
        try:
            moves = [m.to_dict() for m in self.plan(goals)]
        except PlanningError as exc:
            report.status = "refused"
            self._finish(report, wall0, message=f"could not be done: {exc}")
            return report
        report.skill = self.skill.name  # built (checkpoints loaded) before anything moves
        tall = [n for n in self.scene.object_names if self._skill_for(n) is not self.skill]
        if tall:
            self.emit("info", message=f"objects that tip easily ({', '.join(tall)}) are moved with "
                      f"{self._skill_for(tall[0]).name}: it pushes them low, keeping them upright")
        if self.skill_warning:
            self.emit("info", message=self.skill_warning)
        self.emit("plan", moves=moves, skill=report.skill)
        try:
            for stage in stages(goals):
                if not self._run_stage(stage, report):
                    break
        finally:
            self._finish(report, wall0)
        return report

    def _with_symmetry(self, goal: MoveGoal) -> MoveGoal:
        """``goal`` with a free yaw when its object is an upright cylinder (its yaw cannot be seen or matter)."""
        if goal.yaw_free or not yaw_symmetric(self.scene, goal.object):
            return goal
        return goal.model_copy(update={"yaw_free": True})

    # ------------------------------------------------------------------ one stage
    def _run_stage(self, stage: dict[str, MoveGoal], report: TaskReport) -> bool:
        """Run one stage; False when the task must stop (cancelled)."""
        w = self._watch
        assert w is not None
        active = {n: g.pose for n, g in stage.items() if n not in w.toppled}
        starts = self.poses()
        attempts = {n: 0 for n in self.scene.object_names}
        failures = dict(attempts)
        stuck = dict(attempts)
        given_up: set[str] = set()
        verified: dict[str, Pose2D] = {}
        expected = dict(starts)
        queue: list[Move] = []
        limit = (self.config.max_attempts + 2) * len(self.scene.object_names) + 4
        for step in range(limit):
            if self._cancelled(report):
                return False
            before = self.seen()
            self._seen_again(step, before, stage, active, report)
            poses = {n: s.pose for n, s in before.items()}
            if self._note_drift(step, poses, expected, active, verified):
                queue.clear()
            pending = {n: t for n, t in active.items() if n not in verified and n not in given_up and n not in w.toppled}
            pending.update({n: eased_home(self.scene, poses, n, t, self.config.planner)
                            for n, t in pending.items() if n in w.restores})
            try:
                move = self._next_move(queue, poses, pending, fixed=set(w.toppled) | given_up)
            except PlanningError as exc:
                self.emit("info", step, message=f"cannot continue: {exc}")
                return True
            if move is None:
                if self._look_for_hidden(step, stage, active, report):
                    continue  # an object lost after a move is back, with a goal of this stage
                return True
            name = move.object
            if move.home is not None and name not in active:  # a bystander parked out of the way
                active[name] = move.home
                w.restores.add(name)
                self.emit("info", step, message=f"{name} is in the way: parking it, it goes back afterwards")
            attempts[name] += 1
            result, after = self._step(step, move, poses, starts.get(name, poses[name]), attempts[name])
            report.results.append(result)
            if result.status == "cancelled":
                report.status, report.message = "cancelled", result.message
                return False
            incidents = len(report.incidents)
            self._check_others(step, result, before, after, active, report)
            if self._cancelled(report):  # a stop from the user also stops the robot: a cancel, not a fault
                return False
            if self._robot_stopped():  # a device or sensor failure latched the stop path: nothing may move
                self._halt_note = (f"the robot stopped during '{result.label}' ({result.message}); it moves again "
                                   "only after the stop is cleared (rig.clear_stop(); ':clear' in the TUI)")
                self.emit("info", step, message=self._halt_note)
                return False
            if not result.success or len(report.incidents) > incidents:
                queue.clear()  # the world is not as the plan predicted
            if result.crowded_by:
                w.apart.setdefault(name, set()).update(result.crowded_by)
            if not result.success:
                if not (result.crowded and self._hand_over(step, result)):  # not counted: another hand tries
                    self._count_failure(step, result, poses[name], after[name].pose, failures, stuck, given_up)
            elif move.kind == "place":
                verified[name] = after[name].pose
            expected = {n: s.pose for n, s in after.items()}
            self.last_object = name
        self.emit("info", message=f"stage stopped after {limit} steps")
        return True

    def _count_failure(self, step: int, result: StepResult, before: Pose2D, after: Pose2D, failures: dict[str, int],
                       stuck: dict[str, int], given_up: set[str]) -> None:
        """Count a failed attempt (and one that brought the object no closer); give up on the object after
        ``max_attempts`` or ``max_no_progress`` of them."""
        name = result.object
        failures[name] += 1
        stuck[name] += self._no_progress(before, after, result.target)
        if failures[name] >= self.config.max_attempts or stuck[name] >= self.config.max_no_progress:
            given_up.add(name)
            why = "no progress" if stuck[name] >= self.config.max_no_progress else "failed"
            self.emit("info", step, message=f"{name}: {why} in {failures[name]} attempt(s) (last: "
                      f"{result.message}); giving up on it")

    def _hand_over(self, step: int, result: StepResult) -> bool:
        """After a ``crowded`` result: whether another skill (``tall_skill``) takes the object over from now on
        (it was not already moving it)."""
        w, name = self._watch, result.object
        assert w is not None
        if self.config.skill or self.config.tall_skill is None or name in w.crowded:
            return False
        before = self._skill_for(name)
        w.crowded.add(name)
        after = self._skill_for(name)
        if after is before:
            return False
        self.emit("info", step, message=f"{before.name} has no room for its hand beside {name}'s neighbours: "
                  f"{after.name} moves it instead")
        return True

    def _next_move(self, queue: list[Move], poses: dict[str, Pose2D], pending: dict[str, Pose2D],
                   fixed: set[str]) -> Move | None:
        """The plan's next move while it still fits the tracked ``poses``, else the first of a fresh plan (the
        rest goes to ``queue``) that leaves the ``fixed`` objects (toppled, given up) where they are; None when
        nothing is pending."""
        if queue and queue[0].object in pending and queue[0].object not in fixed \
                and move_is_clear(self.scene, poses, queue[0], self.config.planner):
            return queue.pop(0)
        apart = self._watch.apart if self._watch is not None else {}
        plan = plan_all(self.scene, poses, pending, self.config.planner, fixed=fixed, apart=apart) if pending else []
        queue[:] = plan[1:]
        return plan[0] if plan else None

    def _note_drift(self, step: int, poses: dict[str, Pose2D], expected: dict[str, Pose2D],
                    active: dict[str, Pose2D], verified: dict[str, Pose2D]) -> bool:
        """Objects that moved since the last check although nobody pushed them: re-plan (and re-queue a placed
        one that was knocked off its target). True when any did."""
        moved = [n for n, p in poses.items() if self._shifted(n, expected[n], p, self.config.drift_m,
                                                              math.degrees(self.config.drift_rad))]
        if moved and step > 0:
            self.emit("replan", step, drifted=moved,
                      off_target=[n for n in moved if n in active and not self._done(n, poses[n], active[n])])
        for n in [n for n in verified if self._shifted(n, verified[n], poses[n], self.config.drift_m,
                                                         math.degrees(self.config.drift_rad))]:
            verified.pop(n)  # knocked off its target: queue it again
        return bool(moved) and step > 0

    def _check_others(self, step: int, result: StepResult, before: dict[str, Seen], after: dict[str, Seen],
                      active: dict[str, Pose2D], report: TaskReport) -> None:
        """Compare every object with its pose before the move: toppled ones leave the plan; disturbed ones
        without a target of their own are put back where they were."""
        w = self._watch
        assert w is not None
        cfg = self.config
        for n in self.scene.object_names:
            b, a = before[n], after[n]
            if n in w.toppled:
                continue
            if a.tilt_deg > cfg.toppled_deg or (a.lost and not b.lost) or (n == result.object and result.object_toppled):
                inc = Incident(n, "toppled", result.label, a.pose.distance_to(b.pose), self._turn_deg(n, b.pose, a.pose),
                               a.tilt_deg)
                w.toppled[n] = result.label
                if a.lost and a.tilt_deg <= cfg.toppled_deg:
                    w.hidden[n] = (b.pose, result.label)
                active.pop(n, None)
            elif n != result.object and self._shifted(n, b.pose, a.pose, cfg.disturbed_m, cfg.disturbed_deg):
                inc = self._disturbed(n, result.label, b.pose, a, active)
            else:
                continue
            report.incidents.append(inc)
            logger.warning(inc.message)
            self.emit("info", step, message=inc.message)

    def _disturbed(self, name: str, label: str, before: Pose2D, now: Seen, active: dict[str, Pose2D]) -> Incident:
        """The incident of ``name`` moved from ``before`` to where it is ``now`` during the move ``label``; with
        no target of its own it goes back to ``before`` (into ``active``, and must be back at the end)."""
        w = self._watch
        assert w is not None
        w.disturbed_by.setdefault(name, label)
        if name not in active:
            active[name] = before
            w.restores.add(name)
        return Incident(name, "disturbed", label, now.pose.distance_to(before), self._turn_deg(name, before, now.pose),
                        now.tilt_deg)

    def _look_for_hidden(self, step: int, stage: dict[str, MoveGoal], active: dict[str, Pose2D],
                         report: TaskReport) -> bool:
        """Before a stage ends with objects lost after a move (``_Watch.hidden``) not yet looked for: the hand
        lifts and moves aside from them, the tracker gets ``hidden_look_s``; whether one came back upright
        with a goal still to reach (:meth:`_seen_again`)."""
        w = self._watch
        assert w is not None
        todo = [n for n in w.hidden if n not in w.looked_for]
        if not todo or self.cancel.cancelled:
            return False
        w.looked_for.update(todo)
        if not self._look_aside(todo, self.seen(), self.config.hidden_look_s):
            return False
        pending = len(active)
        self._seen_again(step, self.seen(), stage, active, report)
        return len(active) > pending

    def _seen_again(self, step: int | None, seen: dict[str, Seen], stage: dict[str, MoveGoal], active: dict[str, Pose2D],
                    report: TaskReport) -> None:
        """An object called toppled because it was lost right after a move (``_Watch.hidden``) that the tracker
        sees again upright had only been hidden: its toppled incident is withdrawn, it is planned again (its
        goal, when this stage has one), and it counts as disturbed when it is not where it was before."""
        w = self._watch
        assert w is not None
        cfg = self.config
        for n, (pose, label) in list(w.hidden.items()):
            s = seen[n]
            if s.lost or s.tilt_deg > cfg.toppled_deg:
                continue
            del w.hidden[n]
            w.toppled.pop(n, None)
            report.incidents[:] = [i for i in report.incidents if not (i.object == n and i.kind == "toppled")]
            self.emit("info", step, message=f"{n} is seen again, upright (tilted {s.tilt_deg:.0f} deg): it had "
                      f"been hidden after '{label}', not toppled")
            if n in stage:
                active[n] = stage[n].pose
            if self._shifted(n, pose, s.pose, cfg.disturbed_m, cfg.disturbed_deg):
                inc = self._disturbed(n, label, pose, s, active)
                report.incidents.append(inc)
                self.emit("info", step, message=inc.message)

    def _cancelled(self, report: TaskReport) -> bool:
        """Whether the task was cancelled (then ``report`` says so)."""
        if self.cancel.cancelled:
            report.status, report.message = "cancelled", f"cancelled: {self.cancel.reason}"
        return self.cancel.cancelled

    def _robot_stopped(self) -> bool:
        """Whether the arm or the hand is latched stopped (a skill's device or sensor failure stops both)."""
        return bool(self.rig.arm.stopped or self.rig.hand.stopped)

    def _no_progress(self, before: Pose2D, after: Pose2D, target: Pose2D) -> int:
        """1 when a failed attempt brought the object less than ``progress_fraction`` of the way closer."""
        d0 = before.distance_to(target) + 0.1 * abs(before.yaw_error_to(target))
        d1 = after.distance_to(target) + 0.1 * abs(after.yaw_error_to(target))
        return int(d1 > (1.0 - self.config.progress_fraction) * d0)

    def _shifted(self, name: str, a: Pose2D, b: Pose2D, dist_m: float, turn_deg: float) -> bool:
        return a.distance_to(b) > dist_m or self._turn_deg(name, a, b) > turn_deg

    def _turn_deg(self, name: str, a: Pose2D, b: Pose2D) -> float:
        return 0.0 if yaw_symmetric(self.scene, name) else abs(math.degrees(a.yaw_error_to(b)))

    def _done(self, name: str, pose: Pose2D, target: Pose2D) -> bool:
        return is_done(self.scene, name, pose, target, self.config.planner)

    def _step(self, step: int, move: Move, poses: dict[str, Pose2D], start: Pose2D,
              attempt: int) -> tuple[StepResult, dict[str, Seen]]:
        """Run and verify one move; returns the result and every object as seen after it."""
        name = move.object
        goal = self._with_symmetry(MoveGoal.at(name, move.target, move.reason))
        target = goal.pose
        self.emit("step_start", step, object=name, move_kind=move.kind, attempt=attempt, reason=move.reason, goal=goal)

        def forward(e: SkillEvent) -> None:
            self.emit("skill", step, e)

        skill = self._skill_for(name)
        try:
            res: SkillResult = skill.run(self.rig, goal, forward, self.cancel)
        except ConfigError as exc:  # the skill rejected the goal before moving
            res = SkillResult(False, f"rejected: {exc}", status="rejected")
        stopped = self._robot_stopped()  # the skill latched the stop path: the robot cannot step aside to look
        after = self.seen() if stopped else self.look()
        final = after[name].pose
        pos_err, yaw_err = goal.errors(final)
        w = self._watch
        if move.kind in ("park", "via"):
            ok = pos_err <= self.config.park_tolerance_m
            msg = res.message if not ok else f"{move.kind} point reached within {self.config.park_tolerance_m * 100:.1f} cm"
        elif w is not None and name in w.restores and name not in self._goal_objects:  # back where it was
            home, cfg = w.start[name].pose, self.config
            back_m, back_deg = cfg.restore_fraction * cfg.disturbed_m, cfg.restore_fraction * cfg.disturbed_deg
            ok = not self._shifted(name, home, final, back_m, back_deg)
            msg = (f"back within {back_m * 100:.1f} cm / {back_deg:.0f} deg of where it was" if ok
                   else f"{final.distance_to(home) * 100:.1f} cm / {self._turn_deg(name, home, final):.0f} deg from "
                   f"where it was (back means within {back_m * 100:.1f} cm / {back_deg:.0f} deg)")
        else:
            ok = is_success(start, goal, final, bool(res.metrics.get("self_collision", False)), self.config.success_rule)
            tol = tolerance(start, target, self.config.success_rule)
            msg = res.message if not ok else (f"verified within {tol.pos_m * 100:.1f} cm / "
                                              f"{math.degrees(tol.yaw_rad):.1f} deg")
        if stopped:  # the skill's own failure says why, whatever the move left behind
            msg = res.message
        status: StepStatus = "cancelled" if res.status == "cancelled" else ("succeeded" if ok else "failed")
        skill_time = res.metrics.get("time_s")  # a skill may report None (e.g. no contact was made)
        result = StepResult(name, move.kind, target, ok and status != "cancelled", pos_err, math.degrees(yaw_err),
                            float(skill_time) if skill_time is not None else res.duration_s, attempt, status, msg,
                            skill.name, res.metrics.get("reason") == TOPPLED_REASON,
                            res.metrics.get("reason") == CROWDED_REASON, tuple(res.metrics.get("crowded_by") or ()))
        self.emit("step_done", step, result=result.to_dict())
        return result, after

    # ------------------------------------------------------------------ the outcome
    def _finish(self, report: TaskReport, wall0: float, message: str | None = None) -> None:
        """Every object's outcome from the tracked poses, the one truthful status and its summary line."""
        w = self._watch
        assert w is not None
        now = self.seen()
        self._seen_again(None, now, {}, {}, report)
        last = {g.object: g for g in report.goals}
        ok = report.status not in ("cancelled", "refused")
        for name in self.scene.object_names:
            outcome = self._outcome(name, w, now[name], last.get(name))
            report.objects[name] = outcome
            ok = ok and outcome.status in ("placed", "restored", "untouched")
            if outcome.goal is not None:
                pos_err, yaw_err = outcome.goal.errors(outcome.final)
                report.final[name] = {"pos_err_m": round(pos_err, 4), "yaw_err_deg": round(math.degrees(yaw_err), 2),
                                      "reached": outcome.status == "placed"}
            if outcome.moved:
                self.previous[name] = w.start[name].pose
        if report.status not in ("cancelled", "refused"):
            report.success = ok
            report.status = "succeeded" if ok else "failed"
        if message is None and self._halt_note and report.status != "cancelled":
            message = f"{report.summary()}; {self._halt_note}"
        report.message = message or (report.message if report.status == "cancelled" else report.summary())
        self.emit("done", report=report.to_dict(), wall_s=time.perf_counter() - wall0)

    def _outcome(self, name: str, w: _Watch, now: Seen, goal: MoveGoal | None) -> ObjectOutcome:
        start = w.start[name].pose
        cfg = self.config
        if name in w.toppled:
            return ObjectOutcome(start, now.pose, "toppled", goal, f"toppled during '{w.toppled[name]}'")
        if goal is not None:
            if is_success(start, goal, now.pose, False, cfg.success_rule):
                return ObjectOutcome(start, now.pose, "placed", goal)
            pos_err, yaw_err = goal.errors(now.pose)
            return ObjectOutcome(start, now.pose, "failed", goal, f"is {pos_err * 100:.1f} cm / "
                                 f"{math.degrees(yaw_err):.0f} deg from its goal")
        if self._shifted(name, start, now.pose, cfg.disturbed_m, cfg.disturbed_deg):
            by = w.disturbed_by.get(name)
            where = f"{now.pose.distance_to(start) * 100:.1f} cm from where it was"
            return ObjectOutcome(start, now.pose, "disturbed", None,
                                 f"left {where}" + (f" (moved during '{by}')" if by else ""))
        if name in w.restores:
            return ObjectOutcome(start, now.pose, "restored", None, "put back where it was")
        return ObjectOutcome(start, now.pose, "untouched", None)

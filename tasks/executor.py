"""The long-horizon executor: run a task's moves with a skill, verify, retry, re-plan, report, stop.

:class:`TaskExecutor` takes goals (from a parser, a sorting rule or a layout) and runs them in
*stages*: consecutive goals for different objects form one stage, whose order the planner
(:mod:`tasks.planner`) chooses so nothing is pushed through anything else; a goal for an object that is
already in the stage starts a new stage ("move the book to region 1 and then rotate it"). Within a stage,
every step:

1. reads the tracker; objects that moved although nobody pushed them (drift > ``drift_m`` /
   ``drift_rad``) are reported with a ``replan`` event, and the plan is made afresh from the tracked
   poses (so a placed object that was knocked off its target is queued again);
2. runs the skill on the planned move (``get_skill(skill).run(rig, goal, events, cancel)``);
3. verifies the object's tracked pose against the target with the success rule (paper Sec. 5.1,
   relative to where the goal started; yaw ignored for upright cylinders) and retries up to
   ``max_attempts`` times per object.

A stage ends when every object is verified at its target or out of attempts. :class:`TaskEvent`\\ s
(``plan``, ``step_start``, ``skill``, ``step_done``, ``replan``, ``done``) let a UI follow along; a
:class:`~skills.CancelToken` stops the run at once (the skill stops the robot) and the report says
``cancelled``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

from hardware.errors import ConfigError
from hardware.geometry import Pose2D
from hardware.rig import Rig
from skills import CancelToken, Skill, SkillEvent, SkillResult
from skills.move_goal import MoveGoal, SuccessRule, is_success, tolerance

from .goals import SceneState
from .planner import Move, MoveKind, PlannerConfig, PlanningError, is_done, next_move, plan_all, yaw_symmetric
from .skill_choice import choose_skill

__all__ = ["ExecutorConfig", "StepResult", "TaskEvent", "TaskExecutor", "TaskReport"]


@dataclass(frozen=True)
class ExecutorConfig:
    skill: str | None = None
    """Skill name; None: :data:`tasks.skill_choice.DEFAULT_SKILL` or its fallback."""
    skill_options: dict[str, Any] = field(default_factory=dict)
    max_attempts: int = 3
    """Failed moves allowed per object and stage before it is given up (retries are bounded)."""
    drift_m: float = 0.01
    """An object not being moved that shifts more than this (m) or ``drift_rad`` counts as drifted."""
    drift_rad: float = math.radians(3.0)
    success_rule: SuccessRule = "paper"
    park_tolerance_m: float = 0.03
    """A park move only needs to end this close (m) to its spot."""
    planner: PlannerConfig = field(default_factory=PlannerConfig)


TaskEventKind = Literal["plan", "step_start", "skill", "step_done", "replan", "info", "done"]
"""``plan`` (the ordered moves), ``step_start`` / ``step_done`` (one move), ``skill`` (the skill's own event in
``skill_event``), ``replan`` (objects drifted), ``info`` (``data["message"]`` for people), ``done``."""
StepStatus = Literal["succeeded", "failed", "cancelled"]
"""How one move or a whole task ended."""


@dataclass(frozen=True)
class TaskEvent:
    """A progress event (:data:`TaskEventKind`). ``step``: the step index (from 0) where it applies."""

    kind: TaskEventKind
    time_s: float
    data: dict[str, Any] = field(default_factory=dict)
    step: int | None = None
    skill_event: SkillEvent | None = None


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

    def to_dict(self) -> dict[str, Any]:
        return {"object": self.object, "kind": self.kind, "success": self.success,
                "pos_err_m": round(self.pos_err_m, 4), "yaw_err_deg": round(self.yaw_err_deg, 2),
                "time_s": round(self.time_s, 3), "attempt": self.attempt, "status": self.status,
                "target": {"x": round(self.target.x, 4), "y": round(self.target.y, 4),
                           "yaw_deg": round(math.degrees(self.target.yaw), 2)},
                "message": self.message}


@dataclass
class TaskReport:
    """The outcome of a task: its goals, every step, and whether every goal was reached."""

    goals: list[MoveGoal]
    results: list[StepResult] = field(default_factory=list)
    success: bool = False
    status: StepStatus = "failed"
    message: str = ""
    final: dict[str, dict[str, Any]] = field(default_factory=dict)
    """Per goal object: the final position error (m) and yaw error (deg) against its last goal."""
    skill: str = ""
    """The registered name of the skill that moved the objects (the default may fall back, see
    :data:`tasks.skill_choice.SKILL_PREFERENCE`)."""

    def to_dict(self) -> dict[str, Any]:
        return {"goals": [g.to_dict() for g in self.goals], "results": [r.to_dict() for r in self.results],
                "success": self.success, "status": self.status, "message": self.message, "final": self.final,
                "skill": self.skill}


def stages(goals: list[MoveGoal]) -> list[dict[str, MoveGoal]]:
    """Consecutive goals for distinct objects, grouped (object -> goal)."""
    out: list[dict[str, MoveGoal]] = []
    for g in goals:
        if not out or g.object in out[-1]:
            out.append({})
        out[-1][g.object] = g
    return out


class TaskExecutor:
    """Runs goals on a rig with a skill; see the module docstring. ``events``: a callback for TaskEvents."""

    _task_start: dict[str, Pose2D]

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

    # ------------------------------------------------------------------ state
    @property
    def skill(self) -> Skill:
        if self._skill is None:
            choice = choose_skill(self.config.skill, **self.config.skill_options)
            self._skill, self.skill_warning = choice.skill, choice.warning
        return self._skill

    def poses(self) -> dict[str, Pose2D]:
        """Tracked planar poses of every scene object (m, rad)."""
        frame = self.rig.tracker.read()
        return {n: frame[n].pose2d for n in self.scene.object_names}

    def scene_state(self) -> SceneState:
        """What a parser should ground the next command against: tracked poses and this session's history."""
        return SceneState(self.scene, self.poses(), dict(self.previous), self.last_object)

    def emit(self, kind: TaskEventKind, step: int | None = None, skill_event: SkillEvent | None = None, **data: Any) -> None:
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

        A plan that cannot be found before anything moved raises PlanningError (a ConfigError)."""
        report = TaskReport(list(goals))
        if not goals:
            raise ConfigError("nothing to do: no goals")
        moves = [m.to_dict() for m in self.plan(goals)]
        report.skill = self.skill.name  # built (checkpoints loaded) before anything moves
        if self.skill_warning:
            self.emit("info", message=self.skill_warning)
        self.emit("plan", moves=moves, skill=report.skill)
        wall0 = time.perf_counter()
        self._task_start = self.poses()
        try:
            for stage in stages(goals):
                if not self._run_stage(stage, report):
                    break
        finally:
            self._finish(report, wall0)
        return report

    def _finish(self, report: TaskReport, wall0: float) -> None:
        poses = self.poses()
        last = {g.object: g for g in report.goals}
        ok = True
        for name, g in last.items():
            g = self._with_symmetry(g)
            pos_err, yaw_err = g.errors(poses[name])
            reached = is_success(self._task_start[name], g, poses[name], False, self.config.success_rule)
            report.final[name] = {"pos_err_m": round(pos_err, 4), "yaw_err_deg": round(math.degrees(yaw_err), 2),
                                  "reached": reached}
            ok = ok and reached
            if name in self._task_start and poses[name].distance_to(self._task_start[name]) > self.config.drift_m:
                self.previous[name] = self._task_start[name]
        if report.status != "cancelled":
            report.success = ok
            report.status = "succeeded" if report.success else "failed"
        report.message = report.message or (
            "every goal reached" if report.success else "some goals were not reached")
        self.emit("done", report=report.to_dict(), wall_s=time.perf_counter() - wall0)

    def _run_stage(self, stage: dict[str, MoveGoal], report: TaskReport) -> bool:
        """Run one stage; False when the task must stop (cancelled)."""
        targets = {n: g.pose for n, g in stage.items()}
        starts = self.poses()
        attempts = {n: 0 for n in targets}
        failures = {n: 0 for n in targets}
        verified: dict[str, Pose2D] = {}
        active = dict(targets)
        expected = dict(starts)
        limit = (self.config.max_attempts + 2) * len(self.scene.object_names) + 2
        for step in range(limit):
            if self.cancel.cancelled:
                report.status, report.message = "cancelled", f"cancelled: {self.cancel.reason}"
                return False
            poses = self.poses()
            drifted = [n for n, p in poses.items() if p.distance_to(expected[n]) > self.config.drift_m or (
                not yaw_symmetric(self.scene, n) and abs(expected[n].yaw_error_to(p)) > self.config.drift_rad)]
            if drifted and step > 0:
                self.emit("replan", step, drifted=drifted,
                          off_target=[n for n in drifted if n in active and not self._done(n, poses[n], active[n])])
            for n in [n for n in verified if poses[n].distance_to(verified[n]) > self.config.drift_m or (
                    not yaw_symmetric(self.scene, n) and abs(verified[n].yaw_error_to(poses[n])) > self.config.drift_rad)]:
                verified.pop(n)  # knocked off its target: queue it again
            pending = {n: t for n, t in active.items() if n not in verified}
            try:
                move = next_move(self.scene, poses, pending, self.config.planner) if pending else None
            except PlanningError as exc:
                self.emit("info", step, message=f"cannot continue: {exc}")
                report.message = str(exc)
                return True
            if move is None:
                return True
            name = move.object
            if move.home is not None and name not in active:  # a bystander parked out of the way
                active[name] = move.home
                attempts[name], failures[name] = 0, 0
                self.emit("info", step, message=f"{name} is in the way: parking it, it goes back afterwards")
            if failures[name] >= self.config.max_attempts:
                self.emit("info", step, message=f"{name}: failed {failures[name]} times; giving up on it")
                active.pop(name)
                continue
            attempts[name] += 1
            result, expected = self._step(step, move, poses, starts[name], attempts[name])
            report.results.append(result)
            failures[name] += 0 if result.success else 1
            if result.success and move.kind == "place":
                verified[name] = expected[name]
            self.last_object = name
            if result.status == "cancelled":
                report.status, report.message = "cancelled", result.message
                return False
        self.emit("info", message=f"stage stopped after {limit} steps")
        return True

    def _with_symmetry(self, goal: MoveGoal) -> MoveGoal:
        """``goal`` with a free yaw when its object is an upright cylinder (its yaw cannot be seen or matter)."""
        if goal.yaw_free or not yaw_symmetric(self.scene, goal.object):
            return goal
        return goal.model_copy(update={"yaw_free": True})

    def _done(self, name: str, pose: Pose2D, target: Pose2D) -> bool:
        return is_done(self.scene, name, pose, target, self.config.planner)

    def _step(self, step: int, move: Move, poses: dict[str, Pose2D], start: Pose2D,
              attempt: int) -> tuple[StepResult, dict[str, Pose2D]]:
        """Run and verify one move; returns the result and every object's pose at verification."""
        name = move.object
        goal = self._with_symmetry(MoveGoal.at(name, move.target, move.reason))
        target = goal.pose
        self.emit("step_start", step, object=name, move_kind=move.kind, attempt=attempt, reason=move.reason, goal=goal)

        def forward(e: SkillEvent) -> None:
            self.emit("skill", step, e)

        try:
            res: SkillResult = self.skill.run(self.rig, goal, forward, self.cancel)
        except ConfigError as exc:  # the skill rejected the goal before moving
            res = SkillResult(False, f"rejected: {exc}", status="rejected")
        after = self.poses()
        final = after[name]
        pos_err, yaw_err = goal.errors(final)
        if move.kind in ("park", "via"):
            ok = pos_err <= self.config.park_tolerance_m
        else:
            ok = is_success(start, goal, final, bool(res.metrics.get("self_collision", False)), self.config.success_rule)
        if res.status == "cancelled":
            ok = False
        tol = tolerance(start, target, self.config.success_rule)
        if move.kind in ("park", "via"):
            msg = res.message if not ok else f"{move.kind} point reached within {self.config.park_tolerance_m * 100:.1f} cm"
        else:
            msg = res.message if not ok else (f"verified within {tol.pos_m * 100:.1f} cm / "
                                              f"{math.degrees(tol.yaw_rad):.1f} deg")
        skill_time = res.metrics.get("time_s")  # a skill may report None (e.g. no contact was made)
        result = StepResult(name, move.kind, target, ok, pos_err, math.degrees(yaw_err),
                            float(skill_time) if skill_time is not None else res.duration_s, attempt,
                            "cancelled" if res.status == "cancelled" else ("succeeded" if ok else "failed"), msg)
        self.emit("step_done", step, result=result.to_dict())
        return result, after

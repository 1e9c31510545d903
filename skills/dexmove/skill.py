"""``move_object_to_pose``: the DexMove skill - perceive, establish contact, push in closed loop, verify.

Phases (paper Sec. 4 and Appx. A.3):

1. **perceive** - the tracked start pose; a long object turned far over a short distance gets the swing
   detour's waypoint (:mod:`.swing`);
2. **contact** - :class:`~.contact.ContactStep`: the object cloud, the contact policy's candidates, the
   feasible one, a transit above the objects, the descent;
3. **push** - :class:`~.push.PushLoop`, the 30 Hz step (observe, check, plan, command) until a stop check
   ends it; a slip, a lost contact, a stall or a tilt back-off is followed by a recovery (lift, re-contact)
   up to ``max_recoveries`` times;
4. **verify** - release, settle and measure the final pose against the goal; a release outside the
   tolerances is corrected by a new push up to ``max_corrections`` times.

The learned components are passed in as :class:`~.planners.ContactPlanner`, :class:`~.planners.ForcePlanner`
and :class:`~.planners.MotionPolicy`; by default they are those of ``method`` (:mod:`.methods`).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any, Literal

from hardware.control import CONTROL_PERIOD_S
from hardware.geometry import Pose2D
from hardware.rig import Rig

from ..base import CROWDED_REASON, SkillContext, SkillResult, register_skill
from ..motion import lift_wrist, settle, step_aside
from ..move_goal import MoveGoal, MoveSkill, check_move_goal, is_success, tolerance
from ..observation import Observation, Observer, PoseAverage
from .config import MoveConfig
from .contact import ContactStep
from .hand_safety import HandSafety
from .methods import planners_for
from .planners import ContactPlanner, ForcePlanner, MotionPolicy
from .push import PushLoop
from .recorder import PushRecorder
from .state import RECOVERABLE, PushOutcome, RunState
from .swing import plan_swing

__all__ = ["MoveObjectToPose"]

Verdict = Literal["reached", "correct", "missed"]
"""After a push that ended in success and a release: the goal is verified, a correction follows, or not."""


@register_skill("move_object_to_pose")
class MoveObjectToPose(MoveSkill):
    """Move a named object to ``(x, y, yaw)`` with the DexMove policies (or the given planners)."""

    def __init__(self, method: str = "dexmove", config: MoveConfig | None = None,
                 contact: ContactPlanner | None = None, force: ForcePlanner | None = None,
                 policy: MotionPolicy | None = None, checkpoint_dir: str | None = None,
                 recorder: PushRecorder | None = None, expert_share: float = 0.0, policy_noise_scale: float = 1.0,
                 **config_overrides: Any):
        self.config = MoveConfig.with_overrides(config, config_overrides)
        self.method = method
        self.checkpoint_dir = checkpoint_dir
        self._open_loop = None
        if method == "open_loop":
            self.config = replace(self.config, max_recoveries=0)
            planners = planners_for(method, checkpoint_dir)
            self._open_loop = planners.open_loop
            contact, force, policy = planners.contact, planners.force, planners.policy
        elif contact is None or force is None or policy is None:
            planners = planners_for(method, checkpoint_dir, policy_noise_scale, expert_share, seed=self.config.seed)
            contact, force, policy = contact or planners.contact, force or planners.force, policy or planners.policy
        self.contact, self.force, self.policy = contact, force, policy
        self.safety = HandSafety(self.config.self_collision_margin_m, self.config.self_collision_reflex_m)
        self.push = PushLoop(self.config, force, policy, self.safety)
        self.contact_step = ContactStep(self.config, contact, self.push, self.safety)
        self.recorder = recorder

    @property
    def recorder(self) -> PushRecorder | None:
        """Receives every push segment (``dexmove record rollouts``); None: nothing is recorded."""
        return self.push.recorder

    @recorder.setter
    def recorder(self, recorder: PushRecorder | None) -> None:
        self.push.recorder = self.contact_step.recorder = recorder

    def execute(self, rig: Rig, goal: MoveGoal, ctx: SkillContext) -> SkillResult:
        name = check_move_goal(rig, goal)
        if self._open_loop is not None:
            self._open_loop.object_name = name
        observer = Observer(rig, name)
        self.force.reset()
        run = self._begin(rig, ctx, name, observer, goal)
        if run is None:  # not a device fault: the run fails, the robot is not stopped
            return SkillResult(False, f"the tracker cannot see {name!r}, not even with the hand lifted and moved "
                               "aside", metrics={"reason": "object_lost", "time_s": None})
        success, final = self._attempts(rig, ctx, name, observer, run)
        if final is None:  # the push ended without success: verify what it left
            final = self._verify(rig, ctx, observer)
        return self._result(rig, name, run, final, success)

    def _begin(self, rig: Rig, ctx: SkillContext, name: str, observer: Observer, goal: MoveGoal) -> RunState | None:
        """Perceive the start pose (waiting out a short dropout) and plan the swing detour; None when the
        tracker cannot see the object even with the hand lifted and moved aside."""
        cfg = self.config
        ctx.phase("perceive")
        obs = self._wait_seen(rig, ctx, observer)
        if obs.object_lost:  # e.g. right under the hand's rest pose: lift it and move it aside to look
            lift_wrist(rig, ctx, cfg.approach_clearance_m)
            obs = self._uncover(rig, ctx, observer)
        if obs.object_lost:
            return None
        run = RunState(start=obs.obj_pose2d, goal=goal, t0=rig.clock.now())
        tol = tolerance(run.start, goal.pose, cfg.success_rule)
        ctx.emit("info", start=[run.start.x, run.start.y, run.start.yaw], target=[goal.x, goal.y, goal.yaw],
                 tolerance_m=tol.pos_m, tolerance_rad=tol.yaw_rad)
        run.waypoint = plan_swing(rig, name, obs, goal, cfg, recording=self.recorder is not None)
        if run.waypoint is not None:
            w = run.waypoint
            ctx.emit("info", waypoint=[w.x, w.y, w.yaw], message=f"turning by way of ({w.x:.3f}, {w.y:.3f}) m, "
                     f"{math.degrees(w.yaw):.0f} deg")
        return run

    def _attempts(self, rig: Rig, ctx: SkillContext, name: str, observer: Observer,
                  run: RunState) -> tuple[bool, Pose2D | None]:
        """Contact, push, recover or correct until the goal is verified or the run gives up: (verified, the
        verified pose or None when the run ended without a release)."""
        cfg = self.config
        deadline_s = rig.clock.now() + cfg.max_time_s
        while True:
            contact = self.contact_step.run(rig, ctx, name, observer, run)
            if contact == "none":
                run.reason = run.reason or "no feasible contact pose"
                return False, None
            if run.first_contact_s is None:
                run.first_contact_s = rig.clock.now()
                deadline_s = rig.clock.now() + cfg.max_time_s
            # a descent that tips the object over ends like a push that does: back off, re-contact
            outcome = self.push.run(rig, ctx, observer, run, deadline_s) if contact == "ok" else contact
            if self.recorder is not None:
                self.recorder.end(outcome)
            if outcome == "success":
                verdict, final = self._release(rig, ctx, observer, run, deadline_s)
                if verdict == "correct":
                    continue
                return verdict == "reached", final
            if not self._recover(rig, ctx, observer, run, outcome):
                return False, None

    def _release(self, rig: Rig, ctx: SkillContext, observer: Observer, run: RunState,
                 deadline_s: float) -> tuple[Verdict, Pose2D]:
        """Verify after a successful push; a release outside the tolerances is corrected while allowed."""
        cfg = self.config
        final = self._verify(rig, ctx, observer)
        if is_success(run.start, run.goal, final, rule=cfg.success_rule):
            return "reached", final
        if run.corrections < cfg.max_corrections and rig.clock.now() < deadline_s:
            run.corrections += 1
            pe, ye = run.goal.errors(final)
            ctx.emit("warning", message=f"released outside tolerance ({pe * 100:.1f} cm / {math.degrees(ye):.1f} deg): "
                     f"correcting ({run.corrections}/{cfg.max_corrections})")
            return "correct", final
        run.reason = "outside tolerance after release"
        return "missed", final

    def _recover(self, rig: Rig, ctx: SkillContext, observer: Observer, run: RunState, outcome: PushOutcome) -> bool:
        """Whether to re-establish contact after ``outcome``; sets ``run.reason`` when the run gives up."""
        cfg = self.config
        if outcome == "tilting":
            lift_wrist(rig, ctx, cfg.approach_clearance_m)
            settle(rig, ctx, cfg.settle_s)
            if math.degrees(observer.read().obj_tilt_rad) > cfg.topple_tilt_deg:
                outcome = "toppled"
        if outcome in RECOVERABLE and run.recoveries < cfg.max_recoveries:
            run.recoveries += 1
            ctx.emit("warning", message=f"{outcome}: recovering ({run.recoveries}/{cfg.max_recoveries})")
            if outcome != "tilting":
                lift_wrist(rig, ctx, cfg.approach_clearance_m)
            if outcome == "object_lost" and not self._found_again(rig, ctx, observer):
                run.reason = "object_lost"
                return False
            return True
        run.reason = outcome
        return False

    def _wait_seen(self, rig: Rig, ctx: SkillContext, observer: Observer) -> Observation:
        """Read until the tracker sees the object (a dropout, a hidden marker), for at most ``object_lost_s``;
        the last reading."""
        t_wait = rig.clock.now() + self.config.object_lost_s
        obs = observer.read()
        while obs.object_lost and rig.clock.now() < t_wait:
            rig.clock.sleep(CONTROL_PERIOD_S)
            ctx.step()
            obs = observer.read()
        return obs

    def _found_again(self, rig: Rig, ctx: SkillContext, observer: Observer) -> bool:
        """After the hand lifted off an object the tracker had lost: whether the tracker sees it again
        (:meth:`_uncover`) standing upright."""
        obs = self._uncover(rig, ctx, observer)
        if obs.object_lost:
            ctx.emit("warning", message=f"the tracker still cannot see {observer.object_name!r} with the hand "
                     "lifted and moved aside")
            return False
        return math.degrees(obs.obj_tilt_rad) <= self.config.topple_tilt_deg

    def _uncover(self, rig: Rig, ctx: SkillContext, observer: Observer) -> Observation:
        """With the hand lifted: let the object settle and wait for the tracker to see it; if it does not, move
        the hand aside (``uncover_m`` from where it was last seen; a hovering hand hides a top marker) and wait
        again. The last reading."""
        cfg = self.config
        settle(rig, ctx, cfg.settle_s)
        obs = self._wait_seen(rig, ctx, observer)
        if obs.object_lost:
            ctx.emit("info", message=f"the tracker cannot see {observer.object_name!r}: moving the hand aside")
            step_aside(rig, ctx, obs.obj_pose[:2], cfg.uncover_m)
            obs = self._wait_seen(rig, ctx, observer)
        return obs

    def _verify(self, rig: Rig, ctx: SkillContext, observer: Observer) -> Pose2D:
        """Release (lift the hand clear), let the object settle, and measure its pose as the mean of
        ``verify_frames`` readings (the last pose when the tracker sees none of them)."""
        cfg = self.config
        ctx.phase("verify")
        lift_wrist(rig, ctx, cfg.approach_clearance_m, timeout_s=2.0)
        last = self._uncover(rig, ctx, observer)  # the tracker must see it: a hovering hand can hide it
        frames = max(1, cfg.verify_frames)
        poses = PoseAverage(frames)
        poses.push(last)
        for _ in range(frames - 1):
            rig.clock.sleep(CONTROL_PERIOD_S)
            ctx.step()
            last = observer.read()
            poses.push(last)
        return poses.mean(require_latest=False) or last.obj_pose2d

    def _result(self, rig: Rig, name: str, run: RunState, final: Pose2D, pushed_to_success: bool) -> SkillResult:
        goal = run.goal
        pos_err, yaw_err = goal.errors(final)
        ok = is_success(run.start, goal, final, rule=self.config.success_rule)
        t_contact = run.first_contact_s if run.first_contact_s is not None else rig.clock.now()
        t_end = run.success_s if (ok and run.success_s is not None) else rig.clock.now()
        reason = "" if ok else (run.reason or "outside tolerance")
        metrics = {
            "object": name, "method": self.method, "pos_err_m": pos_err, "yaw_err_rad": yaw_err,
            "yaw_err_deg": math.degrees(yaw_err), "time_s": t_end - t_contact, "contact_time_s": t_contact - run.t0,
            "retries": run.recoveries, "corrections": run.corrections, "chunks": run.chunks, "steps": run.steps,
            "self_collision": False, "final": [final.x, final.y, final.yaw],
            "start": [run.start.x, run.start.y, run.start.yaw], "target": [goal.x, goal.y, goal.yaw],
            "contact_fraction": (run.contact_frames / max(1, run.steps)).round(3).tolist(), "reason": reason,
            "crowded_by": list(run.crowded_by),
        }
        msg = (f"{name}: {'reached' if ok else 'missed'} target, error {pos_err * 100:.1f} cm / "
               f"{math.degrees(yaw_err):.1f} deg" + ("" if ok else f" ({reason})"))
        if not ok and reason == CROWDED_REASON:
            msg = (f"{name}: left where it is: no contact leaves the hand room beside "
                   f"{', '.join(run.crowded_by)}, which it could tip over")
        if ok and not pushed_to_success:
            metrics["reason"] = "settled within tolerance after the push"
        return SkillResult(ok, msg, metrics=metrics)

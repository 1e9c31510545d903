"""``move_object_to_pose``: the DexMove skill - perceive, establish contact, push in closed loop, verify.

Phases (paper Sec. 4 and Appx. A.3):

1. **perceive** - the object point cloud from the depth cameras (or, with no cameras on the rig, from
   the scene geometry at the tracked pose) and the tracked start pose.
2. **contact** - K candidate contact hand poses from the contact policy; the first feasible one
   (wrist inside the workspace, fingertips above the table) is reached through a waypoint above it,
   then the wrist descends (Appx. A.3.2).
3. **push** - at 30 Hz: observe (hand, wrist, object, tactile); every ``execute_steps`` steps the force
   planner gives ``G_{1:T_f}`` and the motion policy T_f future hand states from the last T_p frames,
   which are executed one per step. Stops on success, time-out or failure: object lost or toppled,
   contact lost for too long (then a bounded recovery: lift, re-perceive, re-establish contact), stale
   or NaN sensor data (the robot stops). A long object turned far over a short distance is steered
   through a waypoint first (the swing detour, :mod:`skills.swing`).
4. **verify** - release, settle and measure the final pose against the success rule.

The learned components are passed in as :class:`~skills.planners.ContactPlanner`,
:class:`~skills.planners.ForcePlanner` and :class:`~skills.planners.MotionPolicy`; by default they are
the shipped DexMove checkpoints (:mod:`skills.dexmove_planners`).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field, fields, replace
from typing import Protocol

import numpy as np

from hardware.errors import ConfigError
from hardware.geometry import Pose2D, Pose3D, mat_to_quat, mat_to_rot6d, rot6d_to_mat
from hardware.rig import Rig
from hardware.scene.polygon import point_segment_distance

from .base import Skill, SkillContext, SkillResult, register_skill
from .motion import CONTROL_DT_S, lift_wrist, move_wrist, settle
from .move_goal import (
    MoveGoal,
    SuccessRule,
    Tolerance,
    check_move_goal,
    is_success,
    pose_errors,
    tolerance,
    wrap_angle,
)
from .observation import History, Observation, Observer, PoseAverage, SensorDataError
from .planners import ContactPlanner, ForcePlanner, HandPlan, MotionPolicy

SWING_NEIGHBOUR_MARGIN_M = 0.05
"""The swing detour keeps other objects this far (m) beyond half the object's length from its legs."""
NEIGHBOUR_REACH_M = 0.15
"""A neighbour this close to the wrist's transit path (horizontally, m) is under the spread hand."""
WRIST_TO_TIP_M = 0.24
"""Upper bound of the wrist-to-fingertip distance (m): a candidate whose wrist is lower than this above
the table, with the fingers pointing down, would drive the fingertips into it."""


REFLEX_MAX_RAD = 0.3
"""Largest offset the self-collision reflex adds to one abduction joint (rad)."""

REPLAN_METHODS = ("replan", "replan_wrist_only")
"""Methods whose motion planner is :class:`skills.replan.ReplanPolicy` (the fingers locked in the second)."""
DAGGER_METHODS = {"dagger": "dexmove", "dagger_wrist_only": "wrist_only"}
"""DAgger collection (:mod:`skills.dagger`): the method's learned policy drives, ``replan`` labels."""


@dataclass(frozen=True)
class MoveConfig:
    """Settings of the DexMove closed loop (times in seconds of the rig's clock)."""

    history: int = 5
    """T_p: frames of history fed to the networks."""
    execute_steps: int = 5
    """Steps of each predicted chunk executed before re-planning (<= T_f)."""
    max_time_s: float = 30.0
    """Time-out of the push phase."""
    contact_candidates: int = 16
    """K: contact poses sampled from the contact policy."""
    approach_clearance_m: float = 0.08
    """Height of the waypoint above the contact wrist pose."""
    transit_clearance_m: float | None = 0.03
    """The wrist crosses over to the waypoint no lower than the perceived object's top plus the finger
    length (``WRIST_TO_TIP_M``) plus this, rising first where it is lower: a straight move from the
    previous pose would sweep the fingers through a tall object (cans were knocked over on the way to a
    re-contact). None: straight to the waypoint."""
    neighbour_clearance_m: float | None = None
    """If set, other objects on the table (the rig's scene model at their tracked poses) also rule the
    contact choice: a candidate whose hand comes this close to one (m) is used only when no candidate
    keeps clear. Off by default: at 1 cm it cost the book's in-place turns on the crowded desk (2 of 6
    task commands against 4 of 6 without it) and the desk tidy succeeds without it (4 of 4 seeds). The
    transit crosses above the neighbours near its path either way."""
    guarded_approach_m: float = 0.03
    """When no finger touches the object after the descent (the object is a little farther than perceived,
    or moved since), the hand closes in on it horizontally - the fingertip nearest the perceived cloud
    towards its nearest point - in ``guarded_step_m`` steps until a finger touches, at most this far (m).
    A push begun without contact only spends a second and a recovery before "lost_contact" (a third of
    the keyboard's recoveries in traced failures). 0 disables it."""
    guarded_step_m: float = 0.005
    guarded_stop_moved_m: float = 0.002
    """The guarded approach also stops once the tracked object has moved this far (m) from where it was when
    the approach began: a fingertip touching it with the rigid shell (the back or side of the cap, outside
    the gel the sensor sees) reports no contact, and going on would shove the object. inf: tactile contact
    only."""
    min_tip_height_m: float = 0.004
    max_link_penetration_m: float = 0.004
    """A contact candidate whose palm or finger links reach this deep into the perceived cloud is not
    collision free (it would knock the object while descending; :mod:`dexmove.hand_model`); inf
    disables the check."""
    max_tip_penetration_m: float = 0.01
    """Fingertips may press into the cloud this far (the contact itself, plus perception noise)."""
    table_clearance_m: float | None = None
    """If set, the palm and finger links (not the fingertips) of a contact candidate must stay this far
    above the table top (a link on the table drags and is deflected into the next finger); None: not
    checked."""
    self_collision_margin_m: float = 0.006
    """Every hand command (contact posture, push) keeps links of different fingers this far apart by
    moving their abduction joints apart (:mod:`dexmove.hand_model`); 0 disables the filter."""
    self_collision_reflex_m: float = 0.0025
    """Contact with the object or the table deflects fingers sideways, past what the filter keeps clear on
    the commands: when the *measured* posture brings two fingers' links closer than this, the abduction
    joints are moved apart (to ``self_collision_margin_m`` in the measured posture) for the rest of the
    push segment. 0 disables the reflex."""
    lost_contact_s: float = 1.0
    """No finger in contact for this long ends the push (and triggers a recovery)."""
    topple_tilt_deg: float = 25.0
    """An object tilted this far after the hand has backed off has toppled: the run fails."""
    tilt_backoff_deg: float = 10.0
    """An object tilting this far during the push (a tall can pushed too high or pressed too hard) ends
    the push: the hand lifts off so that it falls back upright, and a recovery re-establishes contact
    (unless it stays tilted past ``topple_tilt_deg``). Well before the tipping point of the benchmark's
    cans (about 35-40 deg); >= ``topple_tilt_deg`` disables the back-off."""
    descent_block_rad: float = 0.3
    """The descent onto the contact pose stops where a finger joint has fallen behind its target by this
    much more (rad) than when the descent began: the object is pressing the fingers back, so they are on
    it already, and going further down bends adjacent fingers into each other. The push starts from
    there. On the large can (seed 0, Fric. B) a normal descent deflected the joints by at most 0.17 rad,
    the descents that ended in a self-collision by 0.58-1.0 rad. Backing off and re-contacting instead,
    as for a tip, used up the recoveries (seed 0: 88.3 / 90.8 % against 95.0 / 95.8 % for stopping).
    ``inf`` disables it."""
    object_lost_s: float = 0.5
    """Pose estimates may drop out (a markerless tracker, an occluded marker): the skill goes on with the
    last pose for up to this long, and only then stops ("object_lost")."""
    max_slip_m: float = 0.04
    """Slip detector: the wrist travelling this far within ``slip_window_s`` while the object moves less
    than ``slip_follow_ratio`` of it (translation plus 0.1 m per radian of turn) means the fingers slide
    along the object instead of moving it: the push ends (and a recovery re-establishes contact)."""
    slip_window_s: float = 1.0
    slip_follow_ratio: float = 0.25
    success_margin: float = 0.7
    """The push stops once the object is within this fraction of the success tolerances (releasing the
    hand disturbs the object a little), or has been within the full tolerances for ``hold_s``."""
    hold_s: float = 1.0
    pose_filter_frames: int = 8
    """The success decisions of the push use the mean of the last this many tracked poses: one reading's
    noise (a markerless tracker, the benchmark's 5 mm / 2 deg) is as large as the tolerance floors
    (1 cm / 3 deg), so a single lucky reading would end the push early. 1 uses each reading alone."""
    verify_frames: int = 12
    """After the release the object's pose is the mean of this many readings (the hand is clear of it)."""
    max_corrections: int = 2
    """When that verification finds the object outside the tolerances (released early, or disturbed by
    the release), contact is re-established and the push resumed, at most this many times, within the
    push time-out."""
    max_recoveries: int = 8
    """Re-contacts after a slip, a lost contact, a stall or a tilt back-off (each costs 1.5-2.5 s). 8 rather
    than 5: 86.7 against 85.8 % (Fric. A, seed 0) and 80.8 against 75.8 % (seed 5) for dexmove, mean
    time 8.6-9.1 s."""
    target_yaw_lookahead_rad: float = 0.6
    """The yaw of the target shown to the networks is at most this far from the object's current yaw (a
    carrot that advances as the object turns), keeping large turns inside what the training data covers;
    inf shows the real target. 0.6 rad against inf (max_recoveries 8, 120 trials each, Fric. A): 87.5
    against 86.7 % (seed 0), 83.3 against 80.8 % (seed 5); keyboard 80 / 55 against 65 / 40 %, book 70 /
    80 against 85 / 85 %."""
    min_shown_residual_m: float = 0.045
    """Residual floor: near the goal the networks are shown a target at least this far (m) from the
    object, along the true residual, while its position is still outside ``success_margin`` of the
    tolerance (a finished component is shown as it is). The success checks use the true target. The
    learned motion shrinks with the distance left, so the last centimetre or degrees were often never
    made up (half of the failures ended within 2.5 cm and 8 deg of the goal). Off while a
    ``recorder`` is attached (recorded segments are labelled with the goal's target). 0: the true
    position. With ``min_shown_turn_rad`` 0.15, on 720 trials (seeds 0 A and B, 3, 5, 6 A, 7 B): 671
    successes against 646 without the floors (51 trials won, 26 lost, p 0.005); keyboard 67 against 60
    of 80 on the first four sets (``docs/evaluation.md``)."""
    min_shown_turn_rad: float = 0.15
    """The same floor for the yaw shown to the networks (rad); 0: the true yaw."""
    swing_min_turn_rad: float = math.radians(30.0)
    """A goal that turns a long object (``swing_min_length_m``) at least this far (rad) while moving it
    less than ``swing_max_distance_m`` is reached by way of a waypoint (:mod:`skills.swing`): out with
    half the turn, then on to the target. Not where another object lies within half the object's length
    plus 5 cm of the detour, or the waypoint is off the table or outside the workspace. inf: never.
    The keyboard's and the book's 200 trials of seeds 0 (Fric. A and B), 3, 5 and 6 (Fric. A): 154
    successes without, 172 with (keyboard 74 -> 77, book 80 -> 95); seed 0 overall 90.8 -> 94.2 % (A)
    and 92.5 -> 94.2 % (B), mean time 8.0 -> 8.5 s and 7.3 -> 8.2 s."""
    swing_max_distance_m: float = 0.25
    swing_min_length_m: float = 0.16
    """The perceived object's longest horizontal extent (m) from which a goal may swing (the keyboard
    and the book, not the cans, the lego or the mouse)."""
    swing_leg_m: float = 0.2
    """Length of each leg of the detour (m). 0.15 (with ``swing_max_distance_m`` 0.15) gained 7 of the
    keyboard and book trials on seeds 3, 5, 6; 0.2 with 0.25 gained 12."""
    swing_reach_m: float = 0.04
    """The waypoint counts as reached (the networks are shown the real target from then on) once the
    object is this close to its position (m)."""
    settle_s: float = 0.4
    success_rule: SuccessRule = "paper"
    seed: int = 0


@dataclass
class _Run:
    start: Pose2D
    target: Pose2D
    t0: float
    first_contact_s: float | None = None
    success_s: float | None = None
    recoveries: int = 0
    corrections: int = 0
    steps: int = 0
    chunks: int = 0
    reason: str = ""
    contact_frames: np.ndarray = field(default_factory=lambda: np.zeros(4))
    trace: list[list[float]] = field(default_factory=list)
    yaw_free: bool = False
    waypoint: Pose2D | None = None
    """The swing detour's waypoint while it is still ahead (:mod:`skills.swing`), else None."""

    def steer(self, pose: Pose2D, reach_m: float) -> Pose2D:
        """The pose the networks are sent towards with the object at ``pose``: the waypoint until the
        object comes within ``reach_m`` (m) of it (then it is dropped for good), else the target."""
        if self.waypoint is not None and math.hypot(pose.x - self.waypoint.x, pose.y - self.waypoint.y) <= reach_m:
            self.waypoint = None
        return self.waypoint if self.waypoint is not None else self.target

    def aim(self, yaw_now: float) -> Pose2D:
        """The target to measure against: with ``yaw_free`` (the goal's yaw does not matter) its position
        at the object's current yaw ``yaw_now`` (rad)."""
        return Pose2D(self.target.x, self.target.y, yaw_now) if self.yaw_free else self.target


def shown_target(pose: np.ndarray, aim: Pose2D, yaw_free: bool, tol: Tolerance, cfg: MoveConfig,
                 yaw_lookahead_rad: float = math.inf) -> np.ndarray:
    """(3,) float32: the target (x, y, yaw) shown to the networks with the object at ``pose`` (x, y, yaw)
    and the true aim ``aim``: the yaw at most ``yaw_lookahead_rad`` ahead, and a residual that is still
    outside ``success_margin`` of the tolerance ``tol`` at least ``min_shown_residual_m`` /
    ``min_shown_turn_rad`` (see :class:`MoveConfig`)."""
    x, y, yaw = (float(v) for v in pose[:3])
    dx, dy = aim.x - x, aim.y - y
    dist = math.hypot(dx, dy)
    if cfg.success_margin * tol.pos_m < dist < cfg.min_shown_residual_m:
        dx, dy = dx * cfg.min_shown_residual_m / dist, dy * cfg.min_shown_residual_m / dist
    dyaw = 0.0 if yaw_free else wrap_angle(aim.yaw - yaw)
    if cfg.success_margin * tol.yaw_rad < abs(dyaw) < cfg.min_shown_turn_rad:
        dyaw = math.copysign(cfg.min_shown_turn_rad, dyaw)
    if math.isfinite(yaw_lookahead_rad):
        dyaw = max(-yaw_lookahead_rad, min(yaw_lookahead_rad, dyaw))
    return np.array([x + dx, y + dy, yaw + dyaw], dtype=np.float32)


@register_skill("move_object_to_pose")
class MoveObjectToPose(Skill[MoveGoal]):
    """Move a named object to ``(x, y, yaw)`` with the DexMove policies (or the given planners)."""

    goal_type = MoveGoal

    def __init__(self, method: str = "dexmove", config: MoveConfig | None = None,
                 contact: ContactPlanner | None = None, force: ForcePlanner | None = None,
                 policy: MotionPolicy | None = None, checkpoint_dir: str | None = None,
                 recorder: PushRecorder | None = None, expert_share: float = 0.0, policy_noise_scale: float = 1.0,
                 **config_overrides):
        if "timeout_s" in config_overrides:  # every skill's name for its time-out (``dexmove eval --timeout-s``)
            config_overrides["max_time_s"] = config_overrides.pop("timeout_s")
        known = {f.name for f in fields(MoveConfig)}
        unknown = sorted(set(config_overrides) - known)
        if unknown:
            raise ConfigError(f"move_object_to_pose: unknown option(s) {unknown}; known: {sorted(known | {'timeout_s'})}")
        self.config = replace(config or MoveConfig(), **config_overrides)
        self.recorder = recorder
        if self.config.execute_steps < 1:
            raise ConfigError(f"execute_steps must be >= 1, got {self.config.execute_steps}")
        self.method = method
        self.checkpoint_dir = checkpoint_dir
        self._open_loop = None
        if method == "open_loop":
            self.config = replace(self.config, max_recoveries=0)
            from .dexmove_planners import load_library
            from .open_loop import OpenLoopReplay

            self._open_loop = OpenLoopReplay(load_library(checkpoint_dir))
            contact = force = policy = self._open_loop
        elif contact is None or force is None or policy is None:
            from .dexmove_planners import load_planners

            base = "dexmove" if method in REPLAN_METHODS else DAGGER_METHODS.get(method, method)
            c, f, p = load_planners(base, checkpoint_dir, policy_noise_scale=float(policy_noise_scale))
            if method in REPLAN_METHODS:  # the learned contact and force planners, the model-based motion planner
                from .replan import ReplanConfig, ReplanPolicy

                p = ReplanPolicy(ReplanConfig(wrist_only=method == "replan_wrist_only"))
            elif method in DAGGER_METHODS:
                from .dagger import DaggerPolicy
                from .replan import ReplanConfig, ReplanPolicy

                expert = ReplanPolicy(ReplanConfig(wrist_only=base == "wrist_only", markov=True))
                p = DaggerPolicy(p, expert, expert_share, seed=self.config.seed)
            contact, force, policy = contact or c, force or f, policy or p
        self.contact, self.force, self.policy = contact, force, policy

    def check_goal(self, rig: Rig, goal: MoveGoal) -> None:
        check_move_goal(rig, goal)

    # ------------------------------------------------------------------ main loop
    def execute(self, rig: Rig, goal: MoveGoal, ctx: SkillContext) -> SkillResult:
        cfg = self.config
        name = check_move_goal(rig, goal)
        target = goal.pose
        if self._open_loop is not None:
            self._open_loop.object_name = name
        observer = Observer(rig, name)
        self.force.reset()
        ctx.phase("perceive")
        obs = observer.read()
        t_wait = rig.clock.now() + cfg.object_lost_s
        while obs.object_lost and rig.clock.now() < t_wait:  # a dropped estimate: wait for the next one
            rig.clock.sleep(CONTROL_DT_S)
            obs = observer.read()
        if obs.object_lost:
            raise SensorDataError(f"the tracker cannot see {name!r}")
        run = _Run(start=obs.obj_pose2d, target=target, t0=rig.clock.now(), yaw_free=goal.yaw_free)
        tol = tolerance(run.start, target, cfg.success_rule)
        ctx.emit("info", start=[run.start.x, run.start.y, run.start.yaw], target=[target.x, target.y, target.yaw],
                 tolerance_m=tol.pos_m, tolerance_rad=tol.yaw_rad)
        run.waypoint = self._plan_swing(rig, name, obs, goal)
        if run.waypoint is not None:
            w = run.waypoint
            ctx.emit("info", waypoint=[w.x, w.y, w.yaw], message=f"turning by way of ({w.x:.3f}, {w.y:.3f}) m, "
                     f"{math.degrees(w.yaw):.0f} deg")
        t_deadline = rig.clock.now() + cfg.max_time_s
        success = False
        while True:
            final_pose: Pose2D | None = None
            contact = self._establish_contact(rig, ctx, name, observer, goal, run)
            if contact == "none":
                run.reason = run.reason or "no feasible contact pose"
                break
            if run.first_contact_s is None:
                run.first_contact_s = rig.clock.now()
                t_deadline = rig.clock.now() + cfg.max_time_s
            # a descent that tips the object over ends like a push that does: back off, re-contact
            outcome = self._push(rig, ctx, observer, goal, run, t_deadline) if contact == "ok" else contact
            if self.recorder is not None:
                self.recorder.end(outcome)
            if outcome == "success":
                final_pose = self._verify(rig, ctx, observer)
                if is_success(run.start, run.aim(final_pose.yaw), final_pose, rule=cfg.success_rule):
                    success = True
                    break
                if run.corrections < cfg.max_corrections and rig.clock.now() < t_deadline:
                    run.corrections += 1
                    pe, ye = pose_errors(final_pose, run.aim(final_pose.yaw))
                    ctx.emit("warning", message=f"released outside tolerance ({pe * 100:.1f} cm / "
                             f"{math.degrees(ye):.1f} deg): correcting ({run.corrections}/{cfg.max_corrections})")
                    continue
                run.reason = "outside tolerance after release"
                break
            if outcome == "tilting":
                lift_wrist(rig, ctx, cfg.approach_clearance_m)
                settle(rig, ctx, cfg.settle_s)
                if math.degrees(observer.read().obj_tilt_rad) > cfg.topple_tilt_deg:
                    outcome = "toppled"
            if outcome in ("lost_contact", "stalled", "slipped", "tilting") and run.recoveries < cfg.max_recoveries:
                run.recoveries += 1
                ctx.emit("warning", message=f"{outcome}: recovering ({run.recoveries}/{cfg.max_recoveries})")
                if outcome != "tilting":
                    lift_wrist(rig, ctx, cfg.approach_clearance_m)
                continue
            run.reason = outcome
            break
        if final_pose is None:  # the push ended without success: verify what it left
            final_pose = self._verify(rig, ctx, observer)
        pos_err, yaw_err = pose_errors(final_pose, run.aim(final_pose.yaw))
        ok = is_success(run.start, run.aim(final_pose.yaw), final_pose, rule=cfg.success_rule)
        t_contact = run.first_contact_s if run.first_contact_s is not None else rig.clock.now()
        t_end = run.success_s if (ok and run.success_s is not None) else rig.clock.now()
        metrics = {
            "object": name, "method": self.method, "pos_err_m": pos_err, "yaw_err_rad": yaw_err,
            "yaw_err_deg": math.degrees(yaw_err), "time_s": t_end - t_contact,
            "contact_time_s": t_contact - run.t0,
            "retries": run.recoveries, "corrections": run.corrections, "chunks": run.chunks, "steps": run.steps, "self_collision": False,
            "final": [final_pose.x, final_pose.y, final_pose.yaw],
            "start": [run.start.x, run.start.y, run.start.yaw], "target": [target.x, target.y, target.yaw],
            "contact_fraction": (run.contact_frames / max(1, run.steps)).round(3).tolist(),
            "reason": "" if ok else (run.reason or "outside tolerance"),
        }
        msg = (f"{name}: {'reached' if ok else 'missed'} target, error {pos_err * 100:.1f} cm / "
               f"{math.degrees(yaw_err):.1f} deg" + ("" if ok else f" ({metrics['reason']})"))
        if ok and not success:
            metrics["reason"] = "settled within tolerance after the push"
        return SkillResult(ok, msg, metrics=metrics)

    def _verify(self, rig: Rig, ctx: SkillContext, observer: Observer) -> Pose2D:
        """Release (lift the hand clear), let the object settle, and measure its pose as the mean of
        ``verify_frames`` readings (the last pose when the tracker sees none of them)."""
        cfg = self.config
        ctx.phase("verify")
        lift_wrist(rig, ctx, cfg.approach_clearance_m, timeout_s=2.0)
        settle(rig, ctx, cfg.settle_s)
        frames = max(1, cfg.verify_frames)
        poses = PoseAverage(frames)
        for i in range(frames):
            if i:
                rig.clock.sleep(CONTROL_DT_S)
                ctx.step()
            last = observer.read()
            poses.push(last)
        return poses.mean(require_latest=False) or last.obj_pose2d

    # ------------------------------------------------------------------ contact
    def _plan_swing(self, rig: Rig, name: str, obs: Observation, goal: MoveGoal) -> Pose2D | None:
        """The swing detour's waypoint for this goal (see ``MoveConfig.swing_min_turn_rad``), or None.
        Never while a ``recorder`` is attached: recorded push segments are labelled with the goal's target
        (``dexmove record rollouts``), and frames steered towards a waypoint would be mislabelled."""
        from .perception_source import neighbour_cloud, object_cloud
        from .swing import swing_waypoints

        cfg = self.config
        start = obs.obj_pose2d
        turn = abs(wrap_angle(goal.yaw - start.yaw))
        if self.recorder is not None or goal.yaw_free or turn < cfg.swing_min_turn_rad:
            return None
        if math.hypot(goal.x - start.x, goal.y - start.y) >= cfg.swing_max_distance_m:
            return None
        xy = object_cloud(rig, name, obs, seed=cfg.seed)[:, :2]
        if len(xy) < 3:
            return None
        xy = xy - xy.mean(axis=0)
        axis = np.linalg.svd(xy, full_matrices=False)[2][0]
        length = float(np.ptp(xy @ axis))
        if length < cfg.swing_min_length_m:
            return None
        ws = rig.arm.workspace
        centre = (np.asarray(ws.lower_m, float)[:2] + np.asarray(ws.upper_m, float)[:2]) / 2
        neighbours = neighbour_cloud(rig, name, seed=cfg.seed)[:, :2]
        reach = length / 2 + SWING_NEIGHBOUR_MARGIN_M
        a, b = np.array([start.x, start.y]), np.array([goal.x, goal.y])
        for w in swing_waypoints(start, goal.pose, cfg.swing_leg_m, toward=(float(centre[0]), float(centre[1]))):
            try:
                check_move_goal(rig, MoveGoal(object=name, x=w.x, y=w.y, yaw=w.yaw))
            except ConfigError:
                continue
            if len(neighbours) and _near_path(neighbours, np.array([a, [w.x, w.y], b]), reach).any():
                continue
            return w
        return None

    def _establish_contact(self, rig: Rig, ctx: SkillContext, name: str, observer: Observer, goal: MoveGoal,
                           run: _Run) -> str:
        """Perceive, pick a contact, go there: "ok", "none" (no feasible contact pose) or "tilting" (the
        descent tipped the object past ``tilt_backoff_deg``: the hand came down on it). A descent whose
        fingers meet the object early (``descent_block_rad``) stops there and counts as "ok"."""
        from .perception_source import neighbour_cloud, object_cloud

        cfg = self.config
        ctx.phase("perceive")
        obs = observer.read()
        cloud = object_cloud(rig, name, obs, seed=cfg.seed + run.recoveries)
        aim = run.steer(obs.obj_pose2d, cfg.swing_reach_m)
        tol = tolerance(run.start, run.target, cfg.success_rule)
        target = self._shown_target(obs, aim, goal, tol)
        ctx.phase("contact")
        cands = self.contact.propose(cloud, obs.obj_pose.astype(np.float32), target, cfg.contact_candidates,
                                     seed=cfg.seed + 101 * run.recoveries)
        bind = getattr(self.policy, "set_object", None)
        if bind is not None:  # planners that use the object's shape (skills.replan) get the cloud
            bind(cloud, obs.obj_pose.astype(np.float32))
        neighbours = neighbour_cloud(rig, name, seed=cfg.seed + run.recoveries)
        choice = self._pick_feasible(rig, cands, cloud, neighbours)
        if choice is None:
            run.reason = "no feasible contact pose among the contact policy's candidates"
            return "none"
        a_hand, pose = choice
        a_hand = self._hand_command(a_hand)
        if self.recorder is not None:
            self.recorder.contact(cloud, np.concatenate([a_hand, mat_to_rot6d(pose.rotation), pose.position]))
        above = Pose3D(pose.position + np.array([0.0, 0.0, cfg.approach_clearance_m]), pose.quat)
        if cfg.transit_clearance_m is not None and len(cloud):
            top = float(np.max(cloud[:, 2]))
            if len(neighbours):
                here = rig.arm.read_state().wrist_pose.position
                near = _near_segment(neighbours[:, :2], here[:2], above.position[:2], NEIGHBOUR_REACH_M)
                top = max(top, float(np.max(neighbours[near, 2], initial=0.0)))
            self._transit(rig, ctx, above, top + WRIST_TO_TIP_M + cfg.transit_clearance_m)
        move_wrist(rig, ctx, above, timeout_s=8.0, tol_m=0.01, hand_targets_rad=a_hand)
        rig.tactile.reset_reference()  # nothing touches the sensors above the object

        def tipping() -> bool:  # the hand is coming down on the object
            return math.degrees(observer.read().obj_tilt_rad) > cfg.tilt_backoff_deg

        lag0 = _joint_lag(rig)

        def pressed_back() -> bool:  # the fingers have met the object on the way down
            return float(np.max(_joint_lag(rig) - lag0)) > cfg.descent_block_rad

        move_wrist(rig, ctx, pose, timeout_s=3.0, tol_m=0.004, abort=lambda: tipping() or pressed_back())
        if tipping():
            return "tilting"
        if pressed_back():
            short = float(rig.arm.read_state().wrist_pose.position[2] - pose.position[2])
            ctx.emit("info", message=f"the fingers met the object {short * 100:.1f} cm above the contact pose: "
                     "the descent stops there")
        if cfg.guarded_approach_m > 0 and len(cloud):
            self._close_in(rig, ctx, observer, cloud)
        return "ok"

    def _close_in(self, rig: Rig, ctx: SkillContext, observer: Observer, cloud: np.ndarray) -> bool:
        """The guarded approach (``guarded_approach_m``): whether a finger touches the object at the end."""
        from dexmove.hand_model import kinematic_hand

        cfg = self.config
        obs = observer.read()
        if obs.in_contact.any():
            return True
        here = rig.arm.read_state().wrist_pose
        hand = kinematic_hand()
        tips = hand.tips(hand.qpos_of(here, obs.a_hand))  # (4, 3)
        pts = np.asarray(cloud, float)
        gaps = np.linalg.norm(pts[None] - tips[:, None], axis=2)  # (4, N)
        f, j = np.unravel_index(int(np.argmin(gaps)), gaps.shape)
        nearest = pts[j, :2] - tips[f, :2]  # the fingertip nearest the object towards its nearest point
        dist = float(np.linalg.norm(nearest))
        if dist < 0.01:  # the fingertips are over the object, not beside it: moving sideways would not help
            return False
        ctx.emit("info", message=f"no finger touches the object after the descent: closing in (up to "
                 f"{cfg.guarded_approach_m * 100:.0f} cm)")
        unit, moved = nearest / dist, 0.0
        start_xy = obs.obj_pose[:2].astype(float)
        while moved < cfg.guarded_approach_m - 1e-9:
            moved = min(moved + cfg.guarded_step_m, cfg.guarded_approach_m)
            pos = here.position.copy()
            pos[:2] += unit * moved
            if not rig.arm.workspace.contains(pos):
                return False
            move_wrist(rig, ctx, Pose3D(pos, here.quat), timeout_s=1.0, tol_m=0.002)
            now = observer.read()
            if now.in_contact.any():
                return True
            if not now.object_lost and float(np.linalg.norm(now.obj_pose[:2] - start_xy)) >= cfg.guarded_stop_moved_m:
                ctx.emit("info", message="the object moved while closing in: a finger touches it outside the "
                         "sensor's gel; the approach stops")
                return True
        return False

    def _transit(self, rig: Rig, ctx: SkillContext, above: Pose3D, clear_z_m: float) -> None:
        """Reach the point ``clear_z_m`` (m, wrist height, clamped to the workspace top) over ``above``:
        straight up from here where the wrist is lower, then across at that height."""
        here = rig.arm.read_state().wrist_pose
        z = min(clear_z_m, rig.arm.workspace.upper_m[2] - 1e-3)
        if z <= above.position[2] + 1e-3:
            return  # the waypoint itself is high enough; the straight move stays above the object
        if here.position[2] < z - 0.005:  # the corners of the path blend: no stop until the waypoint
            move_wrist(rig, ctx, Pose3D(np.array([here.position[0], here.position[1], z]), here.quat), timeout_s=3.0,
                       tol_m=0.015, stop=False)
        move_wrist(rig, ctx, Pose3D(np.array([above.position[0], above.position[1], z]), above.quat), timeout_s=8.0,
                   tol_m=0.02, stop=False)

    def _pick_feasible(self, rig: Rig, cands: np.ndarray, cloud: np.ndarray | None = None,
                       neighbours: np.ndarray | None = None) -> tuple[np.ndarray, Pose3D] | None:
        """The candidate to use among ``cands`` (K, 25): reachable (workspace), fingertips above the table,
        and, given the object ``cloud`` (N, 3), collision free - or, when no reachable one is, the one
        least deep in the object (flat objects often leave no candidate clear of their top surface's
        noisy points); None when none is reachable. Given ``neighbours`` (M, 3), the other objects'
        points, the candidates whose hand keeps ``neighbour_clearance_m`` from them come first."""
        cfg = self.config
        ws = rig.arm.workspace
        check = cloud is not None and len(cloud) and math.isfinite(cfg.max_link_penetration_m)
        if check:
            from dexmove.hand_model import hand_clearance

            clearance = hand_clearance()
            table = -np.inf if cfg.table_clearance_m is None else cfg.table_clearance_m
        feasible, colliding = [], []
        for c in np.asarray(cands, dtype=float):
            if not np.all(np.isfinite(c)):
                continue
            pos = c[22:25]
            if not ws.contains(pos):
                continue
            R = rot6d_to_mat(c[16:22])
            # the fingers extend along the wrist's +z axis; bent fingers reach less far than this bound
            lowest_tip_z = pos[2] - WRIST_TO_TIP_M * max(0.0, -float(R[2, 2]))
            if lowest_tip_z < cfg.min_tip_height_m - 0.06:
                continue
            if check:
                pen = clearance.penetration(np.concatenate([pos, mat_to_quat(R), c[:16]]), cloud, table)
                if (pen.links_m > cfg.max_link_penetration_m or pen.tips_m > cfg.max_tip_penetration_m
                        or pen.table_m > 0.0):
                    colliding.append((pen.links_m + pen.tips_m + pen.table_m, c))
                    continue
            feasible.append(c)
        if not feasible and colliding:
            feasible = [min(colliding, key=lambda pc: pc[0])[1]]
        if not feasible:
            return None
        if neighbours is not None and len(neighbours) and cfg.neighbour_clearance_m is not None:
            from dexmove.hand_model import hand_clearance

            def keeps_clear(c: np.ndarray) -> bool:
                q = np.concatenate([c[22:25], mat_to_quat(rot6d_to_mat(c[16:22])), c[:16]])
                pen = hand_clearance().penetration(q, neighbours, margin_m=cfg.neighbour_clearance_m)
                return pen.links_m <= 0.0 and pen.tips_m <= 0.0

            feasible = [c for c in feasible if keeps_clear(c)] or feasible
        arr = np.stack(feasible)
        # the candidate closest to the feasible set's median: a mode of the policy's distribution
        med = np.median(arr, axis=0)
        best = arr[int(np.argmin(np.linalg.norm(arr - med, axis=1)))]
        return best[:16].astype(float), Pose3D(best[22:25].copy(), mat_to_quat(rot6d_to_mat(best[16:22])))

    # ------------------------------------------------------------------ closed loop
    def _push(self, rig: Rig, ctx: SkillContext, observer: Observer, goal: MoveGoal, run: _Run,
              t_deadline: float) -> str:
        cfg = self.config
        ctx.phase("push")
        history = History(cfg.history)
        plan: HandPlan | None = None
        k = 0
        no_contact_s = 0.0
        best_err = math.inf
        last_progress_s = rig.clock.now()
        aim_to = run.waypoint if run.waypoint is not None else run.target
        window: deque[np.ndarray] = deque(maxlen=max(2, int(round(cfg.slip_window_s / CONTROL_DT_S))))
        lost_s = 0.0
        tol = tolerance(run.start, run.target, cfg.success_rule)
        within_since: float | None = None
        recent = PoseAverage(max(1, cfg.pose_filter_frames))
        abduction = np.zeros(16)  # the self-collision reflex's offset of the hand commands (rad)
        ws_lo = np.asarray(rig.arm.workspace.lower_m, float) + 1e-3
        ws_hi = np.asarray(rig.arm.workspace.upper_m, float) - 1e-3
        planned_cmd: np.ndarray | None = None  # the last hand command as planned, before the safety layers
        while rig.clock.now() < t_deadline:
            obs = observer.read()
            abduction = self._reflex(obs.a_hand, abduction)
            history.push(obs)
            if self.recorder is not None:
                # the training label is the planner's command: the self-collision filter and reflex are
                # applied on top at execution, for the learned policy as for the expert
                self.recorder.step(obs if planned_cmd is None else replace(obs, a_hand_cmd=planned_cmd))
            window.append(np.concatenate([obs.wrist_pos[:2], obs.obj_pose]))
            if _slipping(np.asarray(window), cfg):
                return "slipped"
            steer_to = run.steer(obs.obj_pose2d, cfg.swing_reach_m)
            if steer_to is not aim_to:  # the waypoint was reached: progress counts towards the target now
                aim_to, best_err, last_progress_s = steer_to, math.inf, rig.clock.now()
            target = self._shown_target(obs, steer_to, goal, tol, cfg.target_yaw_lookahead_rad)
            run.steps += 1
            run.contact_frames += obs.in_contact
            lost_s = lost_s + CONTROL_DT_S if obs.object_lost else 0.0
            if lost_s >= cfg.object_lost_s:
                return "object_lost"
            failure = self._failure(obs)
            if failure:
                return failure
            recent.push(obs)
            mean_pose = recent.mean()
            # a held, stale pose proves nothing
            pos_err, yaw_err = ((math.inf, math.inf) if mean_pose is None
                                else pose_errors(mean_pose, run.aim(mean_pose.yaw)))
            if pos_err <= tol.pos_m and yaw_err <= tol.yaw_rad:
                if within_since is None:
                    within_since, run.success_s = rig.clock.now(), rig.clock.now()
                if (pos_err <= cfg.success_margin * tol.pos_m and yaw_err <= cfg.success_margin * tol.yaw_rad) \
                        or rig.clock.now() - within_since >= cfg.hold_s:
                    return "success"
            else:
                within_since, run.success_s = None, None
            no_contact_s = 0.0 if obs.in_contact.any() else no_contact_s + CONTROL_DT_S
            if no_contact_s >= cfg.lost_contact_s:
                return "lost_contact"
            err = _goal_distance(obs, run.aim(float(obs.obj_pose[2])))
            progress = err if aim_to is run.target else _goal_distance(obs, aim_to)
            if progress < best_err - 0.003:
                best_err, last_progress_s = progress, rig.clock.now()
            elif rig.clock.now() - last_progress_s > 4.0:
                return "stalled"
            if plan is not None and plan.finished and k >= plan.horizon:
                return "trajectory_end"
            if plan is None or k >= min(cfg.execute_steps, plan.horizon):
                arrays = history.arrays()
                forces = self.force.plan(arrays, target)
                plan = self.policy.predict(arrays, target, forces, seed=cfg.seed + run.chunks)
                if plan.expert is not None and self.recorder is not None and hasattr(self.recorder, "label"):
                    self.recorder.label(plan.expert, forces)
                run.chunks += 1
                k = 0
            rig.hand.command_positions(self._hand_command(plan.a_hand[k] + abduction))
            planned_cmd = np.asarray(plan.a_hand[k], np.float32)
            quat = mat_to_quat(rot6d_to_mat(plan.wrist_rot6d[k]))
            # a prediction past the workspace is held 1 mm inside it (the arm would refuse it and stop)
            rig.arm.command_wrist_pose(Pose3D(np.clip(plan.wrist_pos[k].astype(float), ws_lo, ws_hi), quat))
            k += 1
            rig.clock.sleep(CONTROL_DT_S)
            ctx.step(obj=[float(v) for v in obs.obj_pose], force_mm=(obs.force * 1e3).round(2).tolist(),
                     in_contact=obs.in_contact.tolist(), error_m=err)
        return "timeout"

    def _shown_target(self, obs: Observation, aim: Pose2D, goal: MoveGoal, tol: Tolerance,
                      yaw_lookahead_rad: float = math.inf) -> np.ndarray:
        """(3,) the target shown to the networks (:func:`shown_target`). Without the residual floors while a
        ``recorder`` is attached: a recorded segment is labelled with the goal's target."""
        cfg = self.config
        if self.recorder is not None:
            cfg = replace(cfg, min_shown_residual_m=0.0, min_shown_turn_rad=0.0)
        return shown_target(obs.obj_pose, aim, goal.yaw_free, tol, cfg, yaw_lookahead_rad)

    def _hand_command(self, a_hand: np.ndarray) -> np.ndarray:
        """``a_hand`` (16,) rad through the self-collision filter (unless it is disabled)."""
        margin = self.config.self_collision_margin_m
        if margin <= 0:
            return np.asarray(a_hand, float)
        from dexmove.hand_model import self_collision_guard

        return self_collision_guard().filter(a_hand, margin)

    def _reflex(self, measured_rad: np.ndarray, offset_rad: np.ndarray) -> np.ndarray:
        """The abduction offset (16,) rad after seeing the measured posture ``measured_rad`` (16,)."""
        cfg = self.config
        if cfg.self_collision_reflex_m <= 0 or cfg.self_collision_margin_m <= 0:
            return offset_rad
        from dexmove.hand_model import self_collision_guard

        guard = self_collision_guard()
        q = np.asarray(measured_rad, float)
        if guard.clearance(q) >= cfg.self_collision_reflex_m:
            return offset_rad
        apart = guard.filter(q, cfg.self_collision_margin_m) - q  # only abduction joints change
        return np.clip(offset_rad + apart, -REFLEX_MAX_RAD, REFLEX_MAX_RAD)

    def _failure(self, obs: Observation) -> str:
        tilt = math.degrees(obs.obj_tilt_rad)
        if tilt > self.config.topple_tilt_deg:
            return "toppled"
        if tilt > self.config.tilt_backoff_deg:
            return "tilting"
        return ""


class PushRecorder(Protocol):
    """Receives each push segment (contact, its 30 Hz observations, its outcome): how closed-loop rollouts
    become training data (``dexmove record rollouts``)."""

    def contact(self, cloud_m: np.ndarray, contact_hand: np.ndarray) -> None:
        """A contact is about to be made: the perceived cloud (N, 3), table frame, and the contact hand pose
        (25,) = A_hand (16), R_wrist 6-D (6), T_wrist (3)."""

    def step(self, obs: Observation) -> None:
        """One observation of the push phase (before this step's command)."""

    # Optional: ``label(plan: HandPlan, forces (T_f, 4))`` - the expert's plan for the state of the last
    # ``step`` (planners that carry one, :mod:`skills.dagger`), the training label of that frame.

    def end(self, outcome: str) -> None:
        """The push segment ended: ``success``, ``lost_contact``, ``slipped``, ``stalled``, ``timeout``..."""


def _near_segment(points: np.ndarray, a: np.ndarray, b: np.ndarray, reach_m: float) -> np.ndarray:
    """(N,) bool: which of ``points`` (N, 2) lie within ``reach_m`` of the segment from ``a`` to ``b``."""
    return _near_path(points, np.stack([np.asarray(a, float), np.asarray(b, float)]), reach_m)


def _near_path(points: np.ndarray, vertices: np.ndarray, reach_m: float) -> np.ndarray:
    """(N,) bool: which of ``points`` (N, 2) lie within ``reach_m`` of the polyline ``vertices`` (K, 2)."""
    d = point_segment_distance(np.asarray(points, float), vertices[:-1], vertices[1:])
    return d.min(axis=1) <= reach_m


def _joint_lag(rig: Rig) -> np.ndarray:
    """(16,) rad: how far each measured hand joint is from its target."""
    state = rig.hand.read_state()
    return np.abs(np.asarray(state.positions_rad, float) - np.asarray(state.targets_rad, float))


def _slipping(window: np.ndarray, cfg: MoveConfig) -> bool:
    """``window`` (n, 5): wrist x, y and object x, y, yaw per frame, oldest first."""
    wrist = float(np.linalg.norm(window[-1, :2] - window[0, :2]))
    obj = float(np.linalg.norm(window[-1, 2:4] - window[0, 2:4])) + 0.1 * abs(float(window[-1, 4] - window[0, 4]))
    return wrist > cfg.max_slip_m and obj < cfg.slip_follow_ratio * wrist


def _goal_distance(obs: Observation, target: Pose2D) -> float:
    """A progress measure: position error plus yaw error scaled by 10 cm per radian."""
    pos, yaw = pose_errors(obs.obj_pose2d, target)
    return pos + 0.1 * yaw

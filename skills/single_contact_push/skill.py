"""The single-contact pusher's execution: approach, stroke, back off, verify, on the 30 Hz clock."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any, Literal

import numpy as np

from hardware import allegro
from hardware.control import CONTROL_HZ, CONTROL_PERIOD_S
from hardware.errors import ConfigError, DexMoveError
from hardware.geometry import Pose2D, Pose3D, wrap_angle
from hardware.rig import Rig
from hardware.scene.polygon import outside_distance
from hardware.scene.schema import ObjectBase

from ..base import SkillContext, SkillResult, register_skill
from ..motion import UNCOVER_M, step_aside
from ..move_goal import MoveGoal, MoveSkill, Tolerance, check_move_goal, is_success, pose_errors, tolerance
from ..observation import ObjectReading, Observer
from ..perception_source import Neighbours, neighbours
from .config import (
    FINGER,
    INDEX_TIP_IN_WRIST_M,
    POKE_POSTURE_RAD,
    STALL_MOVE_M,
    STALL_TURN_RAD,
    SingleContactPushConfig,
)
from .planner import RoomTest, Stroke, StrokePlanner, angle, heading_quat, unit

__all__ = ["Outcome", "SingleContactPush"]

Outcome = Literal["reached", "position_only", "gave_up", "timeout", "object_lost", "toppled", "crowded"]
"""How a run ended: the target verified, the position reached but a round object's yaw out of reach, the
stroke budget spent, the time-out, the tracker lost the object, it toppled, or the hand would have come down
on a neighbour it could knock over (``crowded``, :data:`skills.base.CROWDED_REASON`)."""
FAILED_WHATEVER_THE_POSE: tuple[Outcome, ...] = ("object_lost",)
"""Outcomes that fail even when the last known pose happens to satisfy the success rule."""
BACK_OFF_M = 0.02
"""The fingertip withdraws this far against its heading before lifting (m)."""
SETTLE_STEPS = 6
"""Control steps the object is left alone after a back-off."""
JOINT_GAP_M = 0.008
"""Joint origins of two fingers closer than this count as a self-collision (m)."""


class _Stop(Exception):
    """Internal: the run ends with ``outcome``; the message says why."""

    def __init__(self, outcome: Outcome, message: str):
        super().__init__(message)
        self.outcome = outcome


@dataclass
class _Run:
    """Book-keeping of one run: first contact, contact time, lost-object timer, self-collision flag (s, m)."""

    t0: float
    first_contact_s: float | None = None
    contact_time_s: float = 0.0
    lost_since_s: float | None = None
    self_collision: bool = False
    touching: bool = False
    """Whether the fingertip touched the object at the last control step."""
    steps: int = 0
    end_s: float = 0.0
    strokes: int = 0
    approaches: int = 0
    last_pose: Pose2D | None = None
    """The last pose the tracker gave (the final pose when the tracker cannot be read at the end)."""
    around: Neighbours | None = None
    """The other objects where the tracker saw them when the run began (None: no neighbour guard)."""
    crowded_by: tuple[str, ...] = ()
    """The neighbours that left the hand no room (a ``crowded`` run)."""


@register_skill("single_contact_push")
class SingleContactPush(MoveSkill):
    """Push an object to ``(x, y, yaw)`` with the index fingertip alone (see :mod:`skills.single_contact_push`)."""

    def __init__(self, config: SingleContactPushConfig | None = None, **overrides: Any):
        known = {f.name for f in fields(SingleContactPushConfig)}
        unknown = sorted(set(overrides) - known)
        if unknown:
            raise ConfigError(f"single_contact_push: unknown option(s) {unknown}; known: {sorted(known)}")
        self.config = replace(config or SingleContactPushConfig(), **overrides)

    def check_goal(self, rig: Rig, goal: MoveGoal) -> None:
        name = check_move_goal(rig, goal)
        if rig.scene is None:
            raise ConfigError("single_contact_push needs the rig's scene (object geometry); this rig has none")
        rig.scene.object(name)

    # -- the run
    def execute(self, rig: Rig, goal: MoveGoal, ctx: SkillContext) -> SkillResult:
        cfg = self.config
        name = check_move_goal(rig, goal)
        obj = rig.scene.object(name)
        observer = Observer(rig, name)
        st = _Run(rig.clock.now())
        ctx.phase("perceive")
        rig.tactile.reset_reference()
        try:
            first = self._read_object(rig, observer, st)
        except _Stop as e:  # already toppled (or lost) before the first stroke: nothing to push
            st.end_s = rig.clock.now()
            return self._result(False, str(e), st.last_pose or rig.tracker.read()[name].pose2d, goal, st,
                                outcome=e.outcome)
        if first.lost:
            st.end_s = rig.clock.now()
            return self._result(False, f"the tracker cannot see {name!r}", first.pose, goal, st)
        start = first.pose
        tol = tolerance(start, goal.pose, cfg.success_rule)
        tallest = max(float(o.local_bounds()[1][2] - o.local_bounds()[0][2]) for o in rig.scene.objects)
        z_push, z_safe = cfg.tip_height_m, tallest + cfg.clearance_m + allegro.FINGERTIP_RADIUS_M
        rig.hand.command_positions(POKE_POSTURE_RAD)
        if cfg.neighbour_clearance_m is not None:
            st.around = neighbours(rig, name)
        planner = StrokePlanner(cfg, goal, obj, room=self._room_test(st, z_push))
        try:
            outcome, message = self._strokes(rig, ctx, observer, st, obj, planner, start, tol, z_safe, z_push)
        except _Stop as e:
            outcome, message = e.outcome, str(e)
            if outcome == "crowded":
                self._lift(rig, ctx, observer, st, z_safe)
        st.end_s = rig.clock.now()
        final = self._final_pose(rig, name, st.last_pose or start)
        ok = is_success(start, goal, final, st.self_collision, cfg.success_rule) and outcome not in FAILED_WHATEVER_THE_POSE
        return self._result(ok, message, final, goal, st, start, outcome)

    def _strokes(self, rig: Rig, ctx: SkillContext, observer: Observer, st: _Run, obj: ObjectBase,
                 planner: StrokePlanner, start: Pose2D, tol: Tolerance, z_safe: float,
                 z_push: float) -> tuple[Outcome, str]:
        """Plan, approach and push strokes until the goal is verified or the run gives up."""
        cfg, goal = self.config, planner.goal
        while True:
            pose = self._look(rig, ctx, observer, st, z_safe).pose
            stroke = planner.plan(obj, pose, tol.pos_m, tol.yaw_rad)
            if stroke is None:
                ctx.phase("verify")
                self._back_off(rig, ctx, observer, st, z_safe)
                pose = self._read_object(rig, observer, st).pose
                if is_success(start, goal, pose, st.self_collision, cfg.success_rule):
                    return "reached", "reached the target pose"
                stroke = planner.plan(obj, pose, tol.pos_m, tol.yaw_rad)
                pos_err, yaw_err = pose_errors(pose, goal.pose)
                if stroke is None and pos_err <= tol.pos_m and not planner.can_rotate(obj):
                    return "position_only", (f"position reached, yaw off by {math.degrees(yaw_err):.0f} deg: one "
                                             f"contact cannot turn {obj.name!r} (no lever on its round footprint)")
                if stroke is None and pos_err <= tol.pos_m and planner.turn_blocked(obj, pose, tol.yaw_rad):
                    return "position_only", (f"position reached, yaw off by {math.degrees(yaw_err):.0f} deg: no "
                                             f"contact turns {obj.name!r} without tipping it or leaving the hand "
                                             "no room beside a neighbour")
                if stroke is None:  # within the planner's band but not the success rule: tighten
                    stroke = Stroke("translate", angle(goal.pose.xy - pose.xy), sign=float(planner.can_rotate(obj)))
            if st.strokes >= cfg.max_strokes:
                return "gave_up", f"gave up after {st.strokes} strokes"
            st.strokes += 1
            ctx.phase("contact", mode=stroke.mode, heading_rad=stroke.heading)
            self._approach(rig, ctx, observer, st, obj, pose, stroke, planner, z_safe, z_push)
            st.approaches += 1
            ctx.phase("push", mode=stroke.mode)
            self._push(rig, ctx, observer, st, obj, stroke, planner, tol.pos_m, tol.yaw_rad, z_push)

    # -- sensing (through the skills' Observer: watchdogs and NaN checks)
    def _look(self, rig: Rig, ctx: SkillContext, observer: Observer, st: _Run, z_safe: float) -> ObjectReading:
        """The object's reading; when the tracker has lost it (the hand hiding its marker), the fingertip backs
        off and lifts, and the tracker gets ``lost_timeout_s``, then as long again with the hand moved aside;
        still lost, the run stops ("object_lost")."""
        reading = observer.read_object()
        if not reading.lost:
            return self._read_object(rig, observer, st)
        self._back_off(rig, ctx, observer, st, z_safe)
        for aside in (False, True):
            if aside:
                step_aside(rig, ctx, reading.pose.xy, UNCOVER_M)
            st.lost_since_s = None
            t_end = rig.clock.now() + self.config.lost_timeout_s
            while rig.clock.now() < t_end:
                reading = self._read_object(rig, observer, st)
                if not reading.lost:
                    return reading
                self._tick(rig, ctx, observer, st, mode="settle")
        raise _Stop("object_lost", f"the tracker cannot see {observer.object_name!r} with the hand lifted and "
                    "moved aside")

    def _read_object(self, rig: Rig, observer: Observer, st: _Run) -> ObjectReading:
        return self._checked(observer.read_object(), rig, observer.object_name, st)

    def _checked(self, reading: ObjectReading, rig: Rig, name: str, st: _Run) -> ObjectReading:
        """``reading``, after the lost time-out and the topple check."""
        now = rig.clock.now()
        if reading.lost:
            st.lost_since_s = now if st.lost_since_s is None else st.lost_since_s
            if now - st.lost_since_s > self.config.lost_timeout_s:
                raise _Stop("object_lost", f"the tracker lost {name!r} for {now - st.lost_since_s:.2f} s")
        else:
            st.lost_since_s = None
        st.last_pose = reading.pose
        if reading.tilt_rad > self.config.max_tilt_rad:
            raise _Stop("toppled", f"{name!r} toppled (tilted {math.degrees(reading.tilt_rad):.0f} deg)")
        return reading

    def _stroke_reading(self, rig: Rig, observer: Observer, st: _Run) -> ObjectReading | None:
        """The object during a stroke. While the tracker has lost it (the hand hides its markers) the stroke
        goes on with its dead-reckoned pose (where it was seen, moving with the wrist while the fingertip
        touches it) for ``lost_timeout_s``, or ``lost_contact_s`` in contact; None after that (the stroke
        ends, and :meth:`_look` lifts the hand to uncover it)."""
        reading = observer.read_object()
        pose = observer.dead_reckon(reading, rig.arm.read_state().wrist_pose.to_pose2d(), st.touching)
        if not reading.lost:
            return self._checked(reading, rig, observer.object_name, st)
        now = rig.clock.now()
        st.lost_since_s = now if st.lost_since_s is None else st.lost_since_s
        limit_s = self.config.lost_contact_s if st.touching else self.config.lost_timeout_s
        return ObjectReading(pose, reading.tilt_rad, True) if now - st.lost_since_s <= limit_s else None

    def _tick(self, rig: Rig, ctx: SkillContext, observer: Observer, st: _Run, **telemetry: Any) -> bool:
        """Advance one 30 Hz period; read tactile (watchdog) and the hand (self-collision). Returns contact."""
        rig.clock.sleep(CONTROL_PERIOD_S)
        st.steps += 1
        now = rig.clock.now()
        reading = observer.read_tactile().fingers[FINGER]
        touching = st.touching = bool(reading.in_contact)
        if touching:
            st.contact_time_s += CONTROL_PERIOD_S
            if st.first_contact_s is None:
                st.first_contact_s = now
        hand = observer.read_hand()
        if hand.joint_positions_m is not None and _fingers_too_close(hand.joint_positions_m):
            st.self_collision = True
        if now - st.t0 > self.config.timeout_s:
            raise _Stop("timeout", f"timed out after {self.config.timeout_s:.0f} s")
        ctx.step(contact=touching, depth_m=float(reading.depth_m), **telemetry)
        return touching

    def _final_pose(self, rig: Rig, name: str, fallback: Pose2D) -> Pose2D:
        try:
            return rig.tracker.read()[name].pose2d
        except DexMoveError:
            return fallback

    def _result(self, ok: bool, message: str, final: Pose2D, goal: MoveGoal, st: _Run,
                start: Pose2D | None = None, outcome: Outcome | None = None) -> SkillResult:
        pos_err, yaw_err = pose_errors(final, goal.pose)
        first = st.first_contact_s
        time_s = None if first is None else round(st.end_s - first, 4)
        return SkillResult(ok, message, metrics={
            "pos_err_m": round(pos_err, 5), "yaw_err_rad": round(yaw_err, 5),
            "yaw_err_deg": round(math.degrees(yaw_err), 3), "time_s": time_s,
            "contact_time_s": round(st.contact_time_s, 4), "self_collision": st.self_collision,
            "retries": max(0, st.approaches - 1), "strokes": st.strokes, "reason": outcome,
            "crowded_by": list(st.crowded_by),
            "final_pose": [round(v, 5) for v in final.as_array().tolist()],
            **({"start_pose": [round(v, 5) for v in start.as_array().tolist()]} if start else {}),
        })

    # -- the arm
    def _tip(self, rig: Rig) -> np.ndarray:
        """Measured index fingertip centre (3,), table frame."""
        w = rig.arm.read_state().wrist_pose
        return w.position + w.rotation @ INDEX_TIP_IN_WRIST_M

    def _command_tip(self, rig: Rig, tip: np.ndarray, heading: float) -> None:
        rig.arm.command_wrist_pose(_wrist_for_tip(tip, heading))

    def _crowding(self, st: _Run, tip: np.ndarray, heading: float) -> tuple[str, ...]:
        """The neighbours whose fragile part the hand, fingertip at ``tip`` (3,) and turned to ``heading``,
        comes within ``neighbour_clearance_m`` of (empty without the guard)."""
        if st.around is None or self.config.neighbour_clearance_m is None:
            return ()
        wrist = _wrist_for_tip(tip, heading)
        qpos = np.concatenate([wrist.position, wrist.quat, POKE_POSTURE_RAD])
        return st.around.crowded_by(qpos, self.config.neighbour_clearance_m)

    def _guard(self, st: _Run, tip: np.ndarray, heading: float) -> None:
        """Stop the run (``crowded``) when the hand with its fingertip at ``tip`` (3,) would come within
        ``neighbour_clearance_m`` of a neighbour's fragile part."""
        near = self._crowding(st, tip, heading)
        if near:
            st.crowded_by = near
            raise _Stop("crowded", f"no room for the hand: it would touch {', '.join(near)} where a touch could "
                        "tip it over")

    def _room_test(self, st: _Run, z_push: float) -> RoomTest | None:
        """The stroke planner's room test: the hand clear of the neighbours' fragile parts at a stroke's start
        (``standoff_m`` before the contact), half-way and at its end (None without the guard or anything
        fragile around)."""
        cfg = self.config
        if st.around is None or cfg.neighbour_clearance_m is None or not np.any(st.around.fragile):
            return None
        behind = allegro.FINGERTIP_RADIUS_M + cfg.standoff_m

        def room(contact: np.ndarray, u: np.ndarray, travel_m: float) -> bool:
            start, heading = np.asarray(contact) - u * behind, angle(u)
            return not any(self._crowding(st, np.array([*(start + u * d), z_push]), heading)
                           for d in (0.0, 0.5 * travel_m, travel_m))

        return room

    def _move_tip(self, rig: Rig, ctx: SkillContext, observer: Observer, st: _Run, goal: np.ndarray, heading: float,
                  speed: float, timeout_s: float = 6.0) -> None:
        """Move the fingertip in a straight line to ``goal`` (3,) at ``speed`` while turning to ``heading``."""
        start = self._tip(rig)
        dist = float(np.linalg.norm(goal - start))
        n = max(1, math.ceil(dist / (speed / CONTROL_HZ)))
        for k in range(1, n + 1):
            self._command_tip(rig, start + (goal - start) * (k / n), heading)
            self._tick(rig, ctx, observer, st, mode="move")
        t_end = rig.clock.now() + timeout_s
        while rig.arm.read_state().moving and rig.clock.now() < t_end:
            self._tick(rig, ctx, observer, st, mode="settle")

    def _lift(self, rig: Rig, ctx: SkillContext, observer: Observer, st: _Run, z_safe: float) -> None:
        """Straight up to ``z_safe`` (the way it came down: clear of the neighbours), heading kept."""
        tip = self._tip(rig)
        if tip[2] < z_safe - 0.01:
            heading = angle(rig.arm.read_state().wrist_pose.rotation[:2, 0])
            try:
                self._move_tip(rig, ctx, observer, st, np.array([tip[0], tip[1], z_safe]), heading,
                               self.config.move_speed_m_s, timeout_s=2.0)
            except _Stop:  # the run has ended already; what the tracker says now is reported by the caller
                pass

    def _back_off(self, rig: Rig, ctx: SkillContext, observer: Observer, st: _Run, z_safe: float) -> None:
        """Withdraw the fingertip against its heading, then lift; wait for the object to settle."""
        tip = self._tip(rig)
        heading = angle(rig.arm.read_state().wrist_pose.rotation[:2, 0])
        back = tip.copy()
        back[:2] -= BACK_OFF_M * np.array([math.cos(heading), math.sin(heading)])
        if tip[2] < z_safe - 0.01:
            self._move_tip(rig, ctx, observer, st, back, heading, self.config.push_speed_m_s, timeout_s=1.0)
            self._move_tip(rig, ctx, observer, st, np.array([back[0], back[1], z_safe]), heading,
                           self.config.move_speed_m_s)
        for _ in range(SETTLE_STEPS):
            self._tick(rig, ctx, observer, st, mode="settle")

    def _approach(self, rig: Rig, ctx: SkillContext, observer: Observer, st: _Run, obj: ObjectBase, pose: Pose2D,
                  stroke: Stroke, planner: StrokePlanner, z_safe: float, z_push: float) -> None:
        """Back off and lift (a fingertip lifted while it presses on the object drags that side up: a tall
        stack tips over), move above the start of the stroke while turning the wrist, descend."""
        cfg = self.config
        u = np.array([math.cos(stroke.heading), math.sin(stroke.heading)])
        contact = planner.contact_point(obj, pose, stroke, u)
        start_xy = contact - u * (allegro.FINGERTIP_RADIUS_M + cfg.standoff_m)
        self._guard(st, np.array([*start_xy, z_push]), stroke.heading)
        if self._tip(rig)[2] < z_safe - 0.01:
            self._back_off(rig, ctx, observer, st, z_safe)
        self._move_tip(rig, ctx, observer, st, np.array([*start_xy, z_safe]), stroke.heading, cfg.move_speed_m_s)
        self._move_tip(rig, ctx, observer, st, np.array([*start_xy, z_push]), stroke.heading, cfg.move_speed_m_s)

    def _push(self, rig: Rig, ctx: SkillContext, observer: Observer, st: _Run, obj: ObjectBase, stroke: Stroke,
              planner: StrokePlanner, tol_pos: float, tol_yaw: float, z_push: float) -> None:
        """One stroke, closed loop at 30 Hz on the tracked pose."""
        cfg = self.config
        target = planner.goal.pose
        r = allegro.FINGERTIP_RADIUS_M
        cmd = self._tip(rig)[:2].copy()
        travelled = 0.0
        u = np.array([math.cos(stroke.heading), math.sin(stroke.heading)])
        history: list[np.ndarray] = []
        observer.reset()  # dead reckoning starts from this stroke's first reading
        while travelled < cfg.max_stroke_m:
            reading = self._stroke_reading(rig, observer, st)
            if reading is None:
                return  # hidden too long: end the stroke, look again from above (_look)
            pose = reading.pose
            history.append(pose.as_array())
            if _stalled(history, cfg.stall_steps):
                return  # the object is stuck (or the stroke cannot progress): plan again
            poly = obj.footprint(pose)
            c, aim = planner.centres(obj, pose)
            pos_err, _ = pose_errors(pose, target)
            dyaw = planner.yaw_error(pose)
            step = _stroke_step(cfg, planner, stroke, pose, poly, c, u, aim, pos_err, dyaw, tol_pos, tol_yaw)
            if step is None:
                return
            contact, u, depth = step
            if abs(wrap_angle(angle(u) - stroke.heading)) > cfg.max_heading_change_rad:
                return
            goal_xy = contact - u * r + u * depth
            delta = goal_xy - cmd
            n = float(np.linalg.norm(delta))
            vmax = cfg.push_speed_m_s / CONTROL_HZ
            if n > vmax:
                delta *= vmax / n
            cmd = cmd + delta
            travelled += float(np.linalg.norm(delta))
            self._guard(st, np.array([*cmd, z_push]), stroke.heading)
            self._command_tip(rig, np.array([*cmd, z_push]), stroke.heading)
            self._tick(rig, ctx, observer, st, mode=stroke.mode, pos_err_m=round(pos_err, 4), yaw_err_rad=round(abs(dyaw), 4))
            gap = outside_distance(poly, self._tip(rig)[:2]) - r
            if gap > cfg.contact_loss_m and travelled > cfg.standoff_m + cfg.contact_loss_m:
                return


def _stroke_step(cfg: SingleContactPushConfig, planner: StrokePlanner, stroke: Stroke, pose: Pose2D, poly: np.ndarray,
                 c: np.ndarray, u: np.ndarray, aim: np.ndarray, pos_err: float, dyaw: float, tol_pos: float,
                 tol_yaw: float) -> tuple[np.ndarray, np.ndarray, float] | None:
    """This step's contact (2,), push direction (2,) and press depth (m); None when the stroke is done. ``c`` and
    ``aim`` (2,): the centre of friction where the object is and where the goal wants it, table frame."""
    if stroke.mode == "translate":
        to_target = aim - c
        u_des = unit(0.7 * u + 0.3 * unit(to_target)) if np.linalg.norm(to_target) > 0.03 else u
        if planner.tips(pose, u_des):  # steering towards the target would tip it: hold the direction
            u_des = u
        contact, u = planner.translation_contact(poly, c, u_des, stroke, dyaw)
        remaining = float(to_target @ u)
        if pos_err <= cfg.translate_above_frac * tol_pos or remaining < 0.002:
            return None
        return contact, u, min(cfg.press_m, max(0.0, remaining))
    if stroke.sign * dyaw <= cfg.rotate_above_frac * 0.5 * tol_yaw:
        return None
    contact = pose.transform_points(stroke.contact_local)[0]
    R = np.array([[math.cos(pose.yaw), -math.sin(pose.yaw)], [math.sin(pose.yaw), math.cos(pose.yaw)]])
    return contact, -(R @ stroke.normal_local), cfg.press_m


def _wrist_for_tip(tip: np.ndarray, heading: float) -> Pose3D:
    """The wrist pose that puts the index fingertip at ``tip`` (3,) with the hand turned to ``heading`` (rad)."""
    q = heading_quat(heading)
    return Pose3D(np.asarray(tip, dtype=float) - Pose3D(np.zeros(3), q).rotation @ INDEX_TIP_IN_WRIST_M, q)


def _stalled(history: list[np.ndarray], steps: int) -> bool:
    """Whether the object moved less than the stall thresholds over the last ``steps`` poses (x, y, yaw)."""
    if len(history) <= steps:
        return False
    moved = history[-1] - history[-1 - steps]
    return math.hypot(moved[0], moved[1]) < STALL_MOVE_M and abs(wrap_angle(moved[2])) < STALL_TURN_RAD


def _fingers_too_close(joints_m: np.ndarray, min_gap_m: float = JOINT_GAP_M) -> bool:
    """Whether joint origins (16, 3) of two different fingers come within ``min_gap_m`` (a self-collision proxy
    through the Hand interface; the simulator's contact check is authoritative where available)."""
    j = np.asarray(joints_m).reshape(allegro.NUM_FINGERS, allegro.JOINTS_PER_FINGER, 3)
    for a in range(allegro.NUM_FINGERS):
        for b in range(a + 1, allegro.NUM_FINGERS):
            d = np.linalg.norm(j[a][:, None, :] - j[b][None, :, :], axis=2)
            if float(d.min()) < min_gap_m:
                return True
    return False

"""Single-contact pushing baseline: one fingertip pushes the object to a planar pose with a planner.

It stands in for the paper's gripper baselines (CORN, DyWA; Sec. 5.1): a single contact point, no
learned model, closed loop on the tracked object pose at 30 Hz. The hand holds a fixed posture - the
index finger straight down, the other fingers and the thumb curled away - and the arm moves the index
fingertip (P_TIP, radius r = 12 mm) in a horizontal plane 15 mm above the table.

**Planner.** Each *stroke* starts from the tracked pose and the remaining error:

* *rotate* (yaw error above ``rotate_above_frac`` of its tolerance): a contact point on the object's
  footprint with the inward push direction ``u = -n`` (n: the smoothed outward normal there) whose
  lever ``(p - c) x u`` turns the object the right way; among those, the one with the longest lever
  that also pushes towards the target. The fingertip then follows that point, fixed in the object
  frame, pressing inward, until the yaw error is small, changes sign or the stroke is too long.
* *translate*: push through the centre of friction (the footprint's centroid) along the direction
  from the object to the target; every step re-aims (lateral steering) so the contact stays on the
  line from the target through the current centroid, and the press depth shrinks with the remaining
  distance so the object stops on the target instead of overshooting.

A stroke ends when its goal is met, the needed push direction turns more than
``max_heading_change_rad`` from the wrist's heading, or contact is lost; the hand then *re-approaches*
(lift, move above the new contact, turn the wrist, descend). The skill stops on success (verified
after the fingertip backs off), on time-out, when the object is lost or topples, and on stale sensors
(``StaleSensorError`` from the watchdogs).

Phases: ``perceive`` (read the tracker, plan), ``contact`` (approach), ``push`` (one stroke), ``verify``.
Metrics: ``pos_err_m``, ``yaw_err_rad``, ``yaw_err_deg``, ``time_s`` (first contact to the end, as in the
paper), ``contact_time_s``, ``self_collision``, ``retries`` (re-approaches after the first), ``strokes``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from hardware import allegro
from hardware.control import CONTROL_HZ, CONTROL_PERIOD_S
from hardware.errors import ConfigError, DexMoveError
from hardware.geometry import Pose2D, Pose3D, quat_mul, wrap_angle
from hardware.rig import Rig
from hardware.scene.schema import ObjectBase
from hardware.types import TrackedObject

from .base import Skill, SkillContext, SkillResult, register_skill
from .move_goal import MoveGoal, SuccessRule, check_move_goal, is_success, pose_errors, tolerance

__all__ = [
    "INDEX_TIP_IN_WRIST_M",
    "POKE_POSTURE_RAD",
    "SingleContactPush",
    "SingleContactPushConfig",
    "clamp_to_face",
    "footprint_contacts",
    "pick_face",
    "ray_exit_distance",
]

POKE_POSTURE_RAD = allegro.clip_to_limits(np.deg2rad([0, 10, 10, 5] + [0, 90, 90, 60] * 2 + [40, 10, 10, 10]))
"""(16,) rad: index straight, middle and ring curled up (their tips ~16 cm above the index tip), thumb tucked."""
INDEX_TIP_IN_WRIST_M = np.array([0.0348, 0.055, 0.2249])
"""Index fingertip centre P_TIP in the wrist frame in :data:`POKE_POSTURE_RAD` (m); a test pins it to the hand
model. With the fingers down it sits 22.5 cm below the wrist and 3.5 cm ahead of it, on the palmar side."""
FINGER = 0  # index
Mode = Literal["translate", "rotate"]


@dataclass(frozen=True)
class SingleContactPushConfig:
    """Tuning of the single-contact pusher (metres, seconds, radians)."""

    push_speed_m_s: float = 0.08
    """Fingertip speed while pushing."""
    move_speed_m_s: float = 0.22
    """Fingertip speed for the approach moves (the arm limits it to 0.25 m/s anyway)."""
    tip_height_m: float = 0.015
    """Height of the fingertip centre above the table while pushing."""
    clearance_m: float = 0.05
    """Clearance of the fingertip over the tallest object when moving between contacts."""
    standoff_m: float = 0.02
    """Gap between fingertip surface and object before a stroke starts."""
    press_m: float = 0.015
    """How far inside the object the fingertip aims while pushing (it drives the object at push speed)."""
    max_stroke_m: float = 0.30
    """Longest fingertip travel of one stroke."""
    max_heading_change_rad: float = 0.6
    """Re-approach when the needed push direction turns more than this from the wrist's heading."""
    rotate_above_frac: float = 0.6
    """Rotate while the yaw error exceeds this fraction of the yaw tolerance."""
    translate_above_frac: float = 0.5
    """Translate while the position error exceeds this fraction of the position tolerance."""
    min_lever_m: float = 0.01
    """Shortest useful lever for a rotation push; shapes without one (cylinders) are only translated."""
    contact_loss_m: float = 0.03
    """End the stroke when the fingertip is this far from the object's outline (it slid off)."""
    min_face_m: float = 0.03
    """Footprint edges at least this long are faces a translation pushes flat-on; shorter ones are curve."""
    push_cone_rad: float = 0.35
    """Translation pushes stay within this angle of the pushed face's inward normal (see clamp_to_face)."""
    yaw_steer_m_per_rad: float = 0.15
    """Translation pushes shift the contact sideways by this much per radian of yaw error (steering the yaw)."""
    yaw_steer_max_frac: float = 0.5
    """... by at most this fraction of the object's half-width."""
    stall_steps: int = 20
    """End a stroke when the object moved less than 2 mm and 0.6 deg over this many control steps."""
    timeout_s: float = 45.0
    max_strokes: int = 24
    lost_timeout_s: float = 0.5
    """Fail when the tracker has not seen the object for this long."""
    max_tilt_rad: float = 0.5
    """Fail when the object tilts more than this (toppled)."""
    success_rule: SuccessRule = "paper"

    def __post_init__(self) -> None:
        for name in ("push_speed_m_s", "move_speed_m_s", "tip_height_m", "press_m", "max_stroke_m", "timeout_s",
                     "lost_timeout_s", "max_heading_change_rad"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(f"SingleContactPushConfig.{name} must be a positive number, got {v!r}")
        if self.tip_height_m < allegro.FINGERTIP_RADIUS_M:
            raise ConfigError(f"SingleContactPushConfig.tip_height_m must be >= the fingertip radius "
                              f"{allegro.FINGERTIP_RADIUS_M} m (else it digs into the table), got {self.tip_height_m}")
        if self.max_strokes < 1:
            raise ConfigError(f"SingleContactPushConfig.max_strokes must be >= 1, got {self.max_strokes}")


# ------------------------------------------------------------------------------------------- geometry
def _edge_normals(poly: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Outward unit normals (K, 2) and offsets (K,) of a CCW convex polygon: inside is ``n . x <= b``."""
    e = np.roll(poly, -1, axis=0) - poly
    n = np.stack([e[:, 1], -e[:, 0]], axis=1)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return n, np.einsum("ij,ij->i", n, poly)


def ray_exit_distance(poly: np.ndarray, origin: np.ndarray, direction: np.ndarray) -> float:
    """Distance (m) from ``origin`` (inside the CCW convex polygon (K, 2)) along the unit ``direction`` (2,)
    to the polygon's boundary."""
    n, b = _edge_normals(poly)
    nd = n @ direction
    ok = nd > 1e-12
    return float(np.min((b[ok] - n[ok] @ origin) / nd[ok]))


def clamp_to_face(poly: np.ndarray, origin: np.ndarray, u: np.ndarray, max_off_rad: float) -> np.ndarray:
    """Push direction (2,) within ``max_off_rad`` of the inward normal of the face that the ray from ``origin``
    along ``-u`` leaves the CCW convex polygon (K, 2) through. Pushing a face far off its normal slides the
    fingertip along it and the object moves along the normal instead, turning; inside this cone (about the
    fingertip's friction cone) the object goes where it is pushed."""
    n, b = _edge_normals(poly)
    nd = n @ (-u)
    ok = np.flatnonzero(nd > 1e-12)
    face = ok[int(np.argmin((b[ok] - n[ok] @ origin) / nd[ok]))]
    inward = -n[face]
    off = math.atan2(inward[0] * u[1] - inward[1] * u[0], float(inward @ u))
    if abs(off) <= max_off_rad:
        return u
    a = math.copysign(max_off_rad, off)
    return np.array([inward[0] * math.cos(a) - inward[1] * math.sin(a), inward[0] * math.sin(a) + inward[1] * math.cos(a)])


def pick_face(poly: np.ndarray, u: np.ndarray, min_face_m: float) -> int | None:
    """The edge of a CCW convex polygon (K, 2) at least ``min_face_m`` long whose inward normal is closest to
    the push direction ``u`` (2,): index ``i`` for the edge ``poly[i] -> poly[i + 1]``; None when no edge is
    that long (round outlines)."""
    n, _ = _edge_normals(poly)
    lengths = np.linalg.norm(np.roll(poly, -1, axis=0) - poly, axis=1)
    ok = np.flatnonzero(lengths >= min_face_m)
    if len(ok) == 0:
        return None
    return int(ok[int(np.argmax(-n[ok] @ u))])


def polygon_centroid(poly: np.ndarray) -> np.ndarray:
    """Area centroid (2,) of a CCW polygon (K, 2): the centre of friction under uniform pressure."""
    x, y = poly[:, 0], poly[:, 1]
    x1, y1 = np.roll(x, -1), np.roll(y, -1)
    cross = x * y1 - x1 * y
    area = cross.sum() / 2.0
    if abs(area) < 1e-12:
        return poly.mean(axis=0)
    return np.array([((x + x1) * cross).sum(), ((y + y1) * cross).sum()]) / (6.0 * area)


def footprint_contacts(poly: np.ndarray, spacing_m: float = 0.01, smooth_m: float = 0.015) -> tuple[np.ndarray, np.ndarray]:
    """Candidate contacts on a CCW convex outline (K, 2), object frame: points (M, 2) every ``spacing_m``
    along the boundary (corners excluded by 1 cm) and their outward normals (M, 2), averaged over
    ``smooth_m`` of boundary so that a finely tessellated curve (a mesh, a cylinder) gets smooth normals."""
    n, _ = _edge_normals(poly)
    seg = np.roll(poly, -1, axis=0) - poly
    lengths = np.linalg.norm(seg, axis=1)
    cum = np.concatenate([[0.0], np.cumsum(lengths)])
    perimeter = cum[-1]
    s = np.arange(0.5 * spacing_m, perimeter, spacing_m)
    edge = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(poly) - 1)
    pts = poly[edge] + seg[edge] * ((s - cum[edge]) / lengths[edge])[:, None]
    # smoothed normal: length-weighted average of the edge normals within +-smooth_m along the boundary
    mids = cum[:-1] + lengths / 2.0
    d = np.abs(s[:, None] - mids[None, :])
    d = np.minimum(d, perimeter - d)
    w = lengths[None, :] * (d <= smooth_m + lengths[None, :] / 2.0)
    normals = w @ n
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    # keep points away from sharp corners (where the normal is ill defined)
    sharp = np.einsum("ij,ij->i", normals, n[edge]) < math.cos(math.radians(20))
    return pts[~sharp], normals[~sharp]


def _heading_quat(psi: float) -> np.ndarray:
    """Wrist quaternion with the fingers down and the palmar side facing heading ``psi`` (rad)."""
    return quat_mul(np.array([math.cos(psi / 2), 0.0, 0.0, math.sin(psi / 2)]), allegro.FINGERS_DOWN_QUAT)


def _unit(v: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-12 else np.array([1.0, 0.0])


def _angle(v: np.ndarray) -> float:
    return math.atan2(float(v[1]), float(v[0]))


@dataclass
class _Stroke:
    mode: Mode
    heading: float
    """Wrist heading (rad) for this stroke: the push direction at its start."""
    contact_local: np.ndarray | None = None
    """rotate: the contact point (2,) in the object frame."""
    normal_local: np.ndarray | None = None
    """rotate: its outward normal (2,) in the object frame."""
    sign: float = 0.0
    """rotate: the wanted turning direction (+1 CCW); translate: 1 to steer the yaw, 0 for round objects."""
    face: int | None = None
    """translate: the footprint edge pushed (index into ``local_footprint()``), None for round outlines."""


class _TrialState:
    """Book-keeping of one run: first contact, contact time, lost-object timer, self-collision flag."""

    def __init__(self, t0: float):
        self.t0 = t0
        self.first_contact_s: float | None = None
        self.contact_time_s = 0.0
        self.lost_since_s: float | None = None
        self.self_collision = False
        self.steps = 0
        self.end_s = t0


# ------------------------------------------------------------------------------------------- the skill
@register_skill("single_contact_push")
class SingleContactPush(Skill[MoveGoal]):
    """Push an object to ``(x, y, yaw)`` with the index fingertip alone (see the module docstring)."""

    goal_type = MoveGoal
    _yaw_free = False
    _target_yaw = 0.0

    def __init__(self, config: SingleContactPushConfig | None = None, **overrides):
        base = config or SingleContactPushConfig()
        if overrides:
            from dataclasses import replace

            unknown = sorted(set(overrides) - set(SingleContactPushConfig.__dataclass_fields__))
            if unknown:
                raise ConfigError(f"single_contact_push: unknown option(s) {unknown}; known: "
                                  f"{sorted(SingleContactPushConfig.__dataclass_fields__)}")
            base = replace(base, **overrides)
        self.config = base

    # -- checks
    def check_goal(self, rig: Rig, goal: MoveGoal) -> None:
        name = check_move_goal(rig, goal)
        if rig.scene is None:
            raise ConfigError("single_contact_push needs the rig's scene (object geometry); this rig has none")
        rig.scene.object(name)

    # -- sensing
    def _read_object(self, rig: Rig, name: str, st: _TrialState) -> TrackedObject:
        now = rig.clock.now()
        frame = rig.tracker.read()
        rig.tracker.check_fresh(frame.stamp_s, now)
        obj = frame[name]
        if obj.lost:
            st.lost_since_s = now if st.lost_since_s is None else st.lost_since_s
            if now - st.lost_since_s > self.config.lost_timeout_s:
                raise _Abort(f"the tracker lost {name!r} for {now - st.lost_since_s:.2f} s")
        else:
            st.lost_since_s = None
        tilt = math.acos(max(-1.0, min(1.0, float(obj.pose.rotation[2, 2]))))
        if tilt > self.config.max_tilt_rad:
            raise _Abort(f"{name!r} toppled (tilted {math.degrees(tilt):.0f} deg)")
        return obj

    def _tick(self, rig: Rig, ctx: SkillContext, st: _TrialState, **telemetry) -> bool:
        """Advance one 30 Hz period; read tactile (watchdog) and the hand (self-collision). Returns contact."""
        rig.clock.sleep(CONTROL_PERIOD_S)
        st.steps += 1
        now = rig.clock.now()
        tac = rig.tactile.read()
        rig.tactile.check_fresh(tac.stamp_s, now)
        reading = tac.fingers[FINGER]
        if not np.all(np.isfinite(reading.field)) or not math.isfinite(reading.depth_m):
            raise _Abort("tactile data of the index fingertip is not finite")
        touching = bool(reading.in_contact)
        if touching:
            st.contact_time_s += CONTROL_PERIOD_S
            if st.first_contact_s is None:
                st.first_contact_s = now
        hand = rig.hand.read_state()
        if hand.joint_positions_m is not None and _fingers_too_close(hand.joint_positions_m):
            st.self_collision = True
        if now - st.t0 > self.config.timeout_s:
            raise _Timeout()
        ctx.step(contact=touching, depth_m=float(reading.depth_m), **telemetry)
        return touching

    # -- arm helpers
    def _tip(self, rig: Rig) -> np.ndarray:
        """Measured index fingertip centre (3,), table frame."""
        w = rig.arm.read_state().wrist_pose
        return w.position + w.rotation @ INDEX_TIP_IN_WRIST_M

    def _command_tip(self, rig: Rig, tip: np.ndarray, heading: float) -> None:
        q = _heading_quat(heading)
        wrist = np.asarray(tip, dtype=float) - Pose3D(np.zeros(3), q).rotation @ INDEX_TIP_IN_WRIST_M
        rig.arm.command_wrist_pose(Pose3D(wrist, q))

    def _move_tip(self, rig: Rig, ctx: SkillContext, st: _TrialState, goal: np.ndarray, heading: float,
                  speed: float, timeout_s: float = 6.0) -> None:
        """Move the fingertip in a straight line to ``goal`` (3,) at ``speed`` while turning to ``heading``."""
        start = self._tip(rig)
        dist = float(np.linalg.norm(goal - start))
        n = max(1, math.ceil(dist / (speed / CONTROL_HZ)))
        for k in range(1, n + 1):
            self._command_tip(rig, start + (goal - start) * (k / n), heading)
            self._tick(rig, ctx, st, mode="move")
        t_end = rig.clock.now() + timeout_s
        while rig.arm.read_state().moving and rig.clock.now() < t_end:
            self._tick(rig, ctx, st, mode="settle")

    # -- planning
    def _plan(self, obj: ObjectBase, pose: Pose2D, target: Pose2D, tol_pos: float, tol_yaw: float) -> _Stroke | None:
        cfg = self.config
        pos_err, _ = pose_errors(pose, target)
        dyaw = 0.0 if self._yaw_free else wrap_angle(target.yaw - pose.yaw)
        if abs(dyaw) > cfg.rotate_above_frac * tol_yaw:
            stroke = self._plan_rotation(obj, pose, target, dyaw)
            if stroke is not None:
                return stroke
        if pos_err > cfg.translate_above_frac * tol_pos:
            return self._plan_translation(obj, pose, target)
        return None

    def _plan_translation(self, obj: ObjectBase, pose: Pose2D, target: Pose2D) -> _Stroke:
        poly = obj.footprint(pose)
        centre = polygon_centroid(poly)
        u_des = _unit(target.xy - centre)
        face = pick_face(poly, u_des, self.config.min_face_m)
        stroke = _Stroke("translate", 0.0, sign=1.0 if self._can_rotate(obj) else 0.0, face=face)
        _, u = self._translation_contact(poly, centre, u_des, stroke, 0.0)
        stroke.heading = _angle(u)
        return stroke

    def _can_rotate(self, obj: ObjectBase) -> bool:
        """Whether some contact on the footprint has a lever of at least ``min_lever_m`` (not a cylinder)."""
        poly = obj.local_footprint()
        pts, normals = footprint_contacts(poly)
        c = polygon_centroid(poly)
        lever = (pts[:, 0] - c[0]) * -normals[:, 1] + (pts[:, 1] - c[1]) * normals[:, 0]
        return bool(np.max(np.abs(lever)) >= self.config.min_lever_m)

    def _plan_rotation(self, obj: ObjectBase, pose: Pose2D, target: Pose2D, dyaw: float) -> _Stroke | None:
        poly = obj.local_footprint()
        pts, normals = footprint_contacts(poly)
        c = polygon_centroid(poly)
        u = -normals
        lever = (pts[:, 0] - c[0]) * u[:, 1] - (pts[:, 1] - c[1]) * u[:, 0]
        sign = math.copysign(1.0, dyaw)
        ok = sign * lever >= self.config.min_lever_m
        if not np.any(ok):
            return None
        # push direction in the table frame against the direction to the target
        R = np.array([[math.cos(pose.yaw), -math.sin(pose.yaw)], [math.sin(pose.yaw), math.cos(pose.yaw)]])
        to_target = _unit(target.xy - pose.transform_points(c)[0])
        align = (u @ R.T) @ to_target
        score = np.where(ok, sign * lever / max(1e-6, float(np.max(np.abs(lever)))) + 0.3 * align, -np.inf)
        i = int(np.argmax(score))
        return _Stroke("rotate", _angle(R @ u[i]), pts[i].copy(), normals[i].copy(), sign)

    # -- execution
    def execute(self, rig: Rig, goal: MoveGoal, ctx: SkillContext) -> SkillResult:
        cfg = self.config
        name = check_move_goal(rig, goal)
        obj = rig.scene.object(name)
        target = goal.pose
        self._target_yaw = target.yaw
        self._yaw_free = goal.yaw_free
        st = _TrialState(rig.clock.now())
        ctx.phase("perceive")
        rig.tactile.reset_reference()
        start_obj = self._read_object(rig, name, st)
        if start_obj.lost:
            st.end_s = rig.clock.now()
            return self._result(False, f"the tracker cannot see {name!r}", start_obj.pose2d, target, st, 0, 0)
        start = start_obj.pose2d
        tol = tolerance(start, target, cfg.success_rule)
        tallest = max(float(o.local_bounds()[1][2] - o.local_bounds()[0][2]) for o in rig.scene.objects)
        z_push, z_safe = cfg.tip_height_m, tallest + cfg.clearance_m + allegro.FINGERTIP_RADIUS_M
        rig.hand.command_positions(POKE_POSTURE_RAD)
        strokes = 0
        approaches = 0
        pose = start
        message = ""
        try:
            while True:
                pose = self._read_object(rig, name, st).pose2d
                stroke = self._plan(obj, pose, target, tol.pos_m, tol.yaw_rad)
                if stroke is None:
                    ctx.phase("verify")
                    self._back_off(rig, ctx, st, z_safe)
                    pose = self._read_object(rig, name, st).pose2d
                    if is_success(start, goal, pose, st.self_collision, cfg.success_rule):
                        message = "reached the target pose"
                        break
                    stroke = self._plan(obj, pose, target, tol.pos_m, tol.yaw_rad)
                    pos_err, yaw_err = pose_errors(pose, target)
                    if stroke is None and pos_err <= tol.pos_m and not self._can_rotate(obj):
                        message = (f"position reached, yaw off by {math.degrees(yaw_err):.0f} deg: one contact cannot "
                                   f"turn {name!r} (no lever on its round footprint)")
                        break
                    if stroke is None:  # within the planner's band but not the success rule: tighten
                        stroke = _Stroke("translate", _angle(target.xy - pose.xy), sign=float(self._can_rotate(obj)))
                if strokes >= cfg.max_strokes:
                    message = f"gave up after {strokes} strokes"
                    break
                strokes += 1
                ctx.phase("contact", mode=stroke.mode, heading_rad=stroke.heading)
                self._approach(rig, ctx, st, obj, pose, stroke, z_safe, z_push)
                approaches += 1
                ctx.phase("push", mode=stroke.mode)
                self._push(rig, ctx, st, name, obj, target, stroke, tol.pos_m, tol.yaw_rad, z_push)
        except _Timeout:
            message = f"timed out after {cfg.timeout_s:.0f} s"
        except _Abort as e:
            message = str(e)
        st.end_s = rig.clock.now()
        final = self._final_pose(rig, name, st, pose)
        ok = is_success(start, goal, final, st.self_collision, cfg.success_rule) and not message.startswith(
            ("the tracker", "tactile"))
        return self._result(ok, message, final, target, st, strokes, max(0, approaches - 1), start)

    def _final_pose(self, rig: Rig, name: str, st: _TrialState, fallback: Pose2D) -> Pose2D:
        try:
            frame = rig.tracker.read()
            return frame[name].pose2d
        except DexMoveError:
            return fallback

    def _result(self, ok: bool, message: str, final: Pose2D, target: Pose2D, st: _TrialState, strokes: int,
                retries: int, start: Pose2D | None = None) -> SkillResult:
        pos_err, yaw_err = pose_errors(final, target)
        first = st.first_contact_s
        time_s = None if first is None else round(st.end_s - first, 4)
        return SkillResult(ok, message, metrics={
            "pos_err_m": round(pos_err, 5), "yaw_err_rad": round(yaw_err, 5),
            "yaw_err_deg": round(math.degrees(yaw_err), 3), "time_s": time_s,
            "contact_time_s": round(st.contact_time_s, 4), "self_collision": st.self_collision,
            "retries": retries, "strokes": strokes, "final_pose": [round(v, 5) for v in final.as_array().tolist()],
            **({"start_pose": [round(v, 5) for v in start.as_array().tolist()]} if start else {}),
        })

    def _back_off(self, rig: Rig, ctx: SkillContext, st: _TrialState, z_safe: float) -> None:
        """Withdraw the fingertip 2 cm against its heading, then lift; wait for the object to settle."""
        tip = self._tip(rig)
        w = rig.arm.read_state().wrist_pose
        heading = _angle(w.rotation[:2, 0])
        back = tip.copy()
        back[:2] -= 0.02 * np.array([math.cos(heading), math.sin(heading)])
        if tip[2] < z_safe - 0.01:
            self._move_tip(rig, ctx, st, back, heading, self.config.push_speed_m_s, timeout_s=1.0)
            self._move_tip(rig, ctx, st, np.array([back[0], back[1], z_safe]), heading, self.config.move_speed_m_s)
        for _ in range(6):
            self._tick(rig, ctx, st, mode="settle")

    def _approach(self, rig: Rig, ctx: SkillContext, st: _TrialState, obj: ObjectBase, pose: Pose2D,
                  stroke: _Stroke, z_safe: float, z_push: float) -> None:
        """Lift, move above the start of the stroke while turning the wrist, descend."""
        cfg = self.config
        u = np.array([math.cos(stroke.heading), math.sin(stroke.heading)])
        contact = self._contact_point(obj, pose, stroke, u)
        start_xy = contact - u * (allegro.FINGERTIP_RADIUS_M + cfg.standoff_m)
        tip = self._tip(rig)
        if tip[2] < z_safe - 0.01:
            self._move_tip(rig, ctx, st, np.array([tip[0], tip[1], z_safe]), _angle(
                rig.arm.read_state().wrist_pose.rotation[:2, 0]), cfg.move_speed_m_s)
        self._move_tip(rig, ctx, st, np.array([*start_xy, z_safe]), stroke.heading, cfg.move_speed_m_s)
        self._move_tip(rig, ctx, st, np.array([*start_xy, z_push]), stroke.heading, cfg.move_speed_m_s)

    def _contact_point(self, obj: ObjectBase, pose: Pose2D, stroke: _Stroke, u: np.ndarray) -> np.ndarray:
        """Where the fingertip surface meets the object for this stroke (2,), table frame."""
        if stroke.mode == "rotate":
            return pose.transform_points(stroke.contact_local)[0]
        poly = obj.footprint(pose)
        c = polygon_centroid(poly)
        contact, _ = self._translation_contact(poly, c, u, stroke, 0.0 if self._yaw_free else wrap_angle(self._target_yaw - pose.yaw))
        return contact

    def _translation_contact(self, poly: np.ndarray, c: np.ndarray, u_des: np.ndarray, stroke: _Stroke,
                             dyaw: float) -> tuple[np.ndarray, np.ndarray]:
        """Contact (2,) and push direction (2,), table frame, for a translation towards ``u_des``.

        With a face: the direction is kept within ``push_cone_rad`` of the face's inward normal and the
        contact is where the line of pushing through the centroid ``c`` crosses the face, shifted along it
        by ``-yaw_steer_m_per_rad * dyaw`` (a push right of the centre turns the object CCW) and kept 1.5 cm
        from its corners. Round outlines: the centroid ray (see :meth:`_steered_contact`)."""
        cfg = self.config
        if stroke.face is None:
            u = clamp_to_face(poly, c, u_des, cfg.push_cone_rad)
            return self._steered_contact(poly, c, u, dyaw if stroke.sign else 0.0), u
        p0, p1 = poly[stroke.face], poly[(stroke.face + 1) % len(poly)]
        length = float(np.linalg.norm(p1 - p0))
        e = (p1 - p0) / length
        inward = np.array([-e[1], e[0]])  # CCW polygon: left of the edge is inside
        off = math.atan2(inward[0] * u_des[1] - inward[1] * u_des[0], float(inward @ u_des))
        a = float(np.clip(off, -cfg.push_cone_rad, cfg.push_cone_rad))
        u = np.array([inward[0] * math.cos(a) - inward[1] * math.sin(a), inward[0] * math.sin(a) + inward[1] * math.cos(a)])
        # p0 + s e = c + t u  ->  s from the 2x2 system
        A = np.array([[e[0], -u[0]], [e[1], -u[1]]])
        s_along, _ = np.linalg.solve(A, c - p0)
        if stroke.sign:
            left = np.array([-u[1], u[0]])
            s_along += -cfg.yaw_steer_m_per_rad * dyaw * math.copysign(1.0, float(left @ e))
        margin = min(0.015, length / 4)
        s_along = float(np.clip(s_along, margin, length - margin))
        return p0 + s_along * e, u

    def _steered_contact(self, poly: np.ndarray, c: np.ndarray, u: np.ndarray, dyaw: float) -> np.ndarray:
        """Translation contact (2,), table frame: on the line through the centroid ``c`` along ``u``, shifted
        sideways by ``-yaw_steer_m_per_rad * dyaw`` (at most ``yaw_steer_max_frac`` of the half-width) so
        the push also turns the object by ``dyaw`` (rad; a push right of the centre turns it CCW)."""
        left = np.array([-u[1], u[0]])
        shift = -self.config.yaw_steer_m_per_rad * dyaw
        frac = self.config.yaw_steer_max_frac
        shift = float(np.clip(shift, -frac * ray_exit_distance(poly, c, -left), frac * ray_exit_distance(poly, c, left)))
        origin = c + shift * left
        return origin - u * ray_exit_distance(poly, origin, -u)

    def _push(self, rig: Rig, ctx: SkillContext, st: _TrialState, name: str, obj: ObjectBase, target: Pose2D,
              stroke: _Stroke, tol_pos: float, tol_yaw: float, z_push: float) -> None:
        """One stroke, closed loop at 30 Hz on the tracked pose."""
        cfg = self.config
        r = allegro.FINGERTIP_RADIUS_M
        cmd = self._tip(rig)[:2].copy()
        travelled = 0.0
        u = np.array([math.cos(stroke.heading), math.sin(stroke.heading)])
        history: list[np.ndarray] = []
        while travelled < cfg.max_stroke_m:
            pose = self._read_object(rig, name, st).pose2d
            history.append(pose.as_array())
            if len(history) > cfg.stall_steps:
                moved = history[-1] - history[-1 - cfg.stall_steps]
                if math.hypot(moved[0], moved[1]) < 0.002 and abs(wrap_angle(moved[2])) < 0.01:
                    return  # the object is stuck (or the stroke cannot progress): plan again
            poly = obj.footprint(pose)
            c = polygon_centroid(poly)
            pos_err, _ = pose_errors(pose, target)
            dyaw = wrap_angle(target.yaw - pose.yaw)
            if stroke.mode == "translate":
                to_target = target.xy - c
                u_des = _unit(0.7 * u + 0.3 * _unit(to_target)) if np.linalg.norm(to_target) > 0.03 else u
                contact, u = self._translation_contact(poly, c, u_des, stroke, dyaw)
                remaining = float(to_target @ u)
                if pos_err <= cfg.translate_above_frac * tol_pos or remaining < 0.002:
                    return
                depth = min(cfg.press_m, max(0.0, remaining))
            else:
                if stroke.sign * dyaw <= cfg.rotate_above_frac * 0.5 * tol_yaw:
                    return
                contact = pose.transform_points(stroke.contact_local)[0]
                R = np.array([[math.cos(pose.yaw), -math.sin(pose.yaw)], [math.sin(pose.yaw), math.cos(pose.yaw)]])
                u = -(R @ stroke.normal_local)
                depth = cfg.press_m
            if abs(wrap_angle(_angle(u) - stroke.heading)) > cfg.max_heading_change_rad:
                return
            goal_xy = contact - u * r + u * depth
            step = goal_xy - cmd
            n = float(np.linalg.norm(step))
            vmax = cfg.push_speed_m_s / CONTROL_HZ
            if n > vmax:
                step *= vmax / n
            cmd = cmd + step
            travelled += float(np.linalg.norm(step))
            self._command_tip(rig, np.array([*cmd, z_push]), stroke.heading)
            self._tick(rig, ctx, st, mode=stroke.mode, pos_err_m=round(pos_err, 4), yaw_err_rad=round(abs(dyaw), 4))
            tip = self._tip(rig)[:2]
            gap = _outside_distance(poly, tip) - r
            if gap > cfg.contact_loss_m and travelled > cfg.standoff_m + cfg.contact_loss_m:
                return


def _outside_distance(poly: np.ndarray, p: np.ndarray) -> float:
    """Distance (m) from ``p`` (2,) to a CCW convex polygon (K, 2) (0 inside; an upper bound off the edges)."""
    n, b = _edge_normals(poly)
    return max(0.0, float(np.max(n @ p - b)))


def _fingers_too_close(joints_m: np.ndarray, min_gap_m: float = 0.008) -> bool:
    """Whether joint origins (16, 3) of two different fingers come within ``min_gap_m`` (a self-collision proxy
    through the Hand interface; the simulator's contact check is authoritative where available)."""
    j = np.asarray(joints_m).reshape(allegro.NUM_FINGERS, allegro.JOINTS_PER_FINGER, 3)
    for a in range(allegro.NUM_FINGERS):
        for b in range(a + 1, allegro.NUM_FINGERS):
            d = np.linalg.norm(j[a][:, None, :] - j[b][None, :, :], axis=2)
            if float(d.min()) < min_gap_m:
                return True
    return False


class _Timeout(Exception):
    """Internal: the run's time budget is spent."""


class _Abort(Exception):
    """Internal: the run must stop (object lost or toppled, bad tactile data); the message says why."""

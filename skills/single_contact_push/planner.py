"""The single-contact pusher's stroke planner: which stroke next, where the fingertip meets the object.

Each *stroke* starts from the tracked pose and the remaining error:

* *rotate* (yaw error above ``rotate_above_frac`` of its tolerance): a contact point on the object's
  footprint with the inward push direction ``u = -n`` (n: the smoothed outward normal there) whose
  lever ``(p - c) x u`` turns the object the right way; among those, the one with the longest lever
  that also pushes towards the target;
* *translate*: push through the centre of friction (:meth:`StrokePlanner.centre_local`: the centre of
  mass seen from above, which the base's pressure centres on; a LEGO stack's sits over its bottom brick,
  off its outline's centroid) along the direction from where it is to where it is wanted, on the face
  whose inward normal is closest to it (within 45 deg; else the outline counts as round there), steering
  the yaw by shifting the contact sideways (:meth:`StrokePlanner.steer_m_per_rad`: less on a small base).

Either way a push direction that would tip the object (:mod:`.tipping`: a stack of bricks met high up,
its centre of mass near an edge), or one whose hand would come down on a neighbour it could knock over
(the skill's ``room`` test), is avoided: a rotation uses another contact, a translation is turned to the
nearest direction that keeps the object upright and the hand clear (the closed loop brings it back
towards the target later).

Geometry of footprints comes from :mod:`hardware.scene.polygon`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from hardware import allegro
from hardware.geometry import Pose2D, quat_mul, wrap_angle
from hardware.scene.polygon import (
    clamp_to_face,
    footprint_contacts,
    pick_face,
    polygon_centroid,
    ray_exit_distance,
)
from hardware.scene.schema import ObjectBase

from ..move_goal import MoveGoal, pose_errors
from ..tipping import TipModel
from .config import SingleContactPushConfig

__all__ = ["Mode", "RoomTest", "Stroke", "StrokePlanner", "angle", "heading_quat", "unit"]

Mode = Literal["translate", "rotate"]
RoomTest = Callable[[np.ndarray, np.ndarray, float], bool]
"""``room(contact, u, travel_m)``: whether the hand has room for a stroke that meets the object at
``contact`` (2,) and pushes along ``u`` (2,) (table frame) for about ``travel_m`` (m)."""
ROTATE_TRAVEL_M = 0.03
"""Fingertip travel (m) a rotation stroke is checked for room over: it ends after a short turn."""
ROUND_TURNS = 8
"""Directions tried on each side of the wanted one, for a round outline's translation (up to
``tip_max_turn_rad``)."""


@dataclass
class Stroke:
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


class StrokePlanner:
    """Plans the strokes that move an object to ``goal`` (yaw ignored when it is free)."""

    def __init__(self, config: SingleContactPushConfig, goal: MoveGoal, obj: ObjectBase | None = None,
                 room: RoomTest | None = None):
        self.config, self.goal = config, goal
        self.tip = TipModel(obj, config.tip_height_m) if obj is not None else None
        """The tipping test of the pushed object (None: not tested)."""
        self.room = room
        """The hand's room test (None: not tested)."""
        self._centre: np.ndarray | None = None
        self._contacts: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def centre_local(self, obj: ObjectBase) -> np.ndarray:
        """The centre of friction (2,), object frame, m: the tipping model's centre of mass (uniform density
        assumed) or, without one, the outline's centroid. A push through it slides the object without
        turning it; the centroid of a LEGO stack's outline lies off it when upper bricks overhang."""
        if self._centre is None:
            self._centre = self.tip.com.copy() if self.tip is not None else polygon_centroid(obj.local_footprint())
        return self._centre

    def rotation_contacts(self, obj: ObjectBase) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The footprint's contacts (:func:`~hardware.scene.polygon.footprint_contacts`), object frame: points
        (M, 2), outward normals (M, 2) and the signed lever (M,) of a push along ``-normal`` about the centre
        of friction (m, positive: it turns the object CCW); computed once."""
        if self._contacts is None:
            pts, normals = footprint_contacts(obj.local_footprint())
            c = self.centre_local(obj)
            lever = (pts[:, 0] - c[0]) * -normals[:, 1] + (pts[:, 1] - c[1]) * normals[:, 0]
            self._contacts = pts, normals, lever
        return self._contacts

    def steer_m_per_rad(self) -> float:
        """Sideways shift (m) of a translation's contact per radian of yaw error: ``yaw_steer_m_per_rad``, or
        ``yaw_steer_radii_per_rad`` pivot radii when that is less."""
        cfg = self.config
        if self.tip is None:
            return cfg.yaw_steer_m_per_rad
        return min(cfg.yaw_steer_m_per_rad, cfg.yaw_steer_radii_per_rad * self.tip.pivot_radius_m)

    def centres(self, obj: ObjectBase, pose: Pose2D) -> tuple[np.ndarray, np.ndarray]:
        """The centre of friction (2,), table frame, with the object at ``pose`` and at the goal's pose."""
        c = self.centre_local(obj)
        return pose.transform_points(c)[0], self.goal.pose.transform_points(c)[0]

    def _roomy(self, contact: np.ndarray, u: np.ndarray, travel_m: float) -> bool:
        return self.room is None or self.room(contact, u, travel_m)

    def tips(self, pose: Pose2D, u: np.ndarray) -> bool:
        """Whether pushing the object at ``pose`` along ``u`` (2,), table frame, fails the tipping test."""
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        return self._tips_local(np.array([c * u[0] + s * u[1], -s * u[0] + c * u[1]]))

    def _tips_local(self, u_local: np.ndarray, lever_m: float = 0.0) -> bool:
        """:meth:`tips` for a push direction (2,) in the object frame (False without a tipping test); a push
        whose line passes ``lever_m`` (m) from the centre of mass takes less force
        (:meth:`skills.tipping.TipModel.push_fraction`)."""
        return self.tip is not None and \
            self.tip.margin_m(u_local, self.config.tip_friction, lever_m) < self.config.tip_margin_m

    def yaw_error(self, pose: Pose2D) -> float:
        """The turn still wanted (rad): 0 when the goal's yaw is free."""
        return 0.0 if self.goal.yaw_free else wrap_angle(self.goal.yaw - pose.yaw)

    def plan(self, obj: ObjectBase, pose: Pose2D, tol_pos: float, tol_yaw: float) -> Stroke | None:
        """The next stroke for the object at ``pose`` (None: within the planner's band of the goal).

        The yaw is turned first - unless no translation at the goal's yaw would keep the object upright
        while one at the present yaw would: it then travels at this yaw and turns at the end."""
        target = self.goal.pose
        cfg = self.config
        pos_err, _ = pose_errors(pose, target)
        dyaw = self.yaw_error(pose)
        far = pos_err > cfg.translate_above_frac * tol_pos
        here = self.translation(obj, pose, target, upright_only=True) if far else None
        if abs(dyaw) > cfg.rotate_above_frac * tol_yaw:
            at_goal_yaw = Pose2D(pose.x, pose.y, pose.yaw + dyaw)
            if not far or here is None or self.translation(obj, at_goal_yaw, target, upright_only=True) is not None:
                stroke = self.rotation(obj, pose, target, dyaw)
                if stroke is not None:
                    return stroke
        if not far:
            return None
        return here if here is not None else self.translation(obj, pose, target)

    def translation(self, obj: ObjectBase, pose: Pose2D, target: Pose2D, upright_only: bool = False) -> Stroke | None:
        """A translation stroke towards ``target``: on the face whose inward normal is nearest the way there,
        or, when that push would tip the object or leaves the hand no room, the nearest face and direction
        that would not (within ``tip_max_turn_rad``; None with ``upright_only`` when there is none, else the
        first: a stack whose centre of mass sits near an edge cannot be pushed across it without tipping,
        at any speed)."""
        poly = obj.footprint(pose)
        centre = pose.transform_points(self.centre_local(obj))[0]
        aim = target.transform_points(self.centre_local(obj))[0]
        u_des = unit(aim - centre)
        travel = min(float(np.linalg.norm(aim - centre)), self.config.max_stroke_m)
        face = pick_face(poly, u_des, self.config.min_face_m)
        stroke = Stroke("translate", 0.0, sign=1.0 if self.can_rotate(obj) else 0.0, face=face)
        contact, u = self.translation_contact(poly, centre, u_des, stroke, 0.0)
        if self.tips(pose, u) or not self._roomy(contact, u, travel):
            found = self.upright_face(poly, pose, u_des, travel, centre) if face is not None else \
                self._round_direction(poly, pose, u_des, travel, centre)
            if found is None and upright_only:
                return None
            if found is not None:
                stroke.face, u = found
        stroke.heading = angle(u)
        return stroke

    def upright_face(self, poly: np.ndarray, pose: Pose2D, u_des: np.ndarray, travel_m: float = 0.0,
                     centre: np.ndarray | None = None) -> tuple[int, np.ndarray] | None:
        """The face and push direction (within ``push_cone_rad`` of its inward normal) nearest ``u_des``,
        within ``tip_max_turn_rad`` of it, that keeps the object upright and leaves the hand room for
        ``travel_m``; None when there is none. ``centre`` (2,): the centre of friction, table frame (default:
        the outline's centroid)."""
        cfg = self.config
        c = polygon_centroid(poly) if centre is None else centre
        edges = np.roll(poly, -1, axis=0) - poly
        lengths = np.linalg.norm(edges, axis=1)
        options: list[tuple[float, int, np.ndarray]] = []
        for i in np.flatnonzero(lengths >= cfg.min_face_m):
            e = edges[i] / lengths[i]
            inward = np.array([-e[1], e[0]])
            for a in np.linspace(-cfg.push_cone_rad, cfg.push_cone_rad, 7):
                u = np.array([inward[0] * math.cos(a) - inward[1] * math.sin(a),
                              inward[0] * math.sin(a) + inward[1] * math.cos(a)])
                turn = math.acos(float(np.clip(u @ u_des, -1.0, 1.0)))
                if turn <= cfg.tip_max_turn_rad and not self.tips(pose, u):
                    options.append((turn, int(i), u))
        for _, i, u in sorted(options, key=lambda o: o[0]):  # the room test only for the nearest ones
            contact, _ = self.translation_contact(poly, c, u, Stroke("translate", 0.0, face=i), 0.0)
            if self._roomy(contact, u, travel_m):
                return i, u
        return None

    def _round_direction(self, poly: np.ndarray, pose: Pose2D, u_des: np.ndarray, travel_m: float,
                         c: np.ndarray) -> tuple[None, np.ndarray] | None:
        """For a round outline: the push direction nearest ``u_des``, within ``tip_max_turn_rad`` of it, that
        keeps the object upright and leaves the hand room; None when there is none. ``c`` (2,): the centre of
        friction, table frame."""
        turns = np.linspace(0.0, self.config.tip_max_turn_rad, ROUND_TURNS + 1)[1:]
        for a in [x for t in turns for x in (t, -t)]:
            u = np.array([u_des[0] * math.cos(a) - u_des[1] * math.sin(a), u_des[0] * math.sin(a) + u_des[1] * math.cos(a)])
            if not self.tips(pose, u) and self._roomy(self.steered_contact(poly, c, u, 0.0), u, travel_m):
                return None, u
        return None

    def turn_blocked(self, obj: ObjectBase, pose: Pose2D, tol_yaw: float) -> bool:
        """Whether the object at ``pose`` still needs turning but no rotation contact keeps it upright and
        the hand clear (:meth:`rotation` finds none)."""
        dyaw = self.yaw_error(pose)
        return abs(dyaw) > self.config.rotate_above_frac * tol_yaw and \
            self.rotation(obj, pose, self.goal.pose, dyaw) is None

    def can_rotate(self, obj: ObjectBase) -> bool:
        """Whether some contact on the footprint has a lever of at least ``min_lever_m`` (not a cylinder)."""
        _, _, lever = self.rotation_contacts(obj)
        return bool(np.max(np.abs(lever)) >= self.config.min_lever_m)

    def rotation(self, obj: ObjectBase, pose: Pose2D, target: Pose2D, dyaw: float) -> Stroke | None:
        pts, normals, lever = self.rotation_contacts(obj)
        c = self.centre_local(obj)
        u = -normals
        sign = math.copysign(1.0, dyaw)
        ok = sign * lever >= self.config.min_lever_m
        if self.tip is not None:  # contacts whose push would tip the object are not used
            ok &= np.array([not self._tips_local(v, abs(float(m))) for v, m in zip(u, lever, strict=True)])
        if not np.any(ok):
            return None
        # push direction in the table frame against the direction to the target
        R = np.array([[math.cos(pose.yaw), -math.sin(pose.yaw)], [math.sin(pose.yaw), math.cos(pose.yaw)]])
        to_target = unit(target.transform_points(c)[0] - pose.transform_points(c)[0])
        align = (u @ R.T) @ to_target
        score = sign * lever / max(1e-6, float(np.max(np.abs(lever)))) + 0.3 * align
        at = pose.transform_points(pts)
        for i in sorted(np.flatnonzero(ok), key=lambda k: -score[k]):  # best first; the room test only as needed
            if self._roomy(at[i], R @ u[i], ROTATE_TRAVEL_M):  # not one that leaves the hand no room
                return Stroke("rotate", angle(R @ u[i]), pts[i].copy(), normals[i].copy(), sign)
        return None

    def contact_point(self, obj: ObjectBase, pose: Pose2D, stroke: Stroke, u: np.ndarray) -> np.ndarray:
        """Where the fingertip surface meets the object for this stroke (2,), table frame."""
        if stroke.mode == "rotate":
            return pose.transform_points(stroke.contact_local)[0]
        poly = obj.footprint(pose)
        c = pose.transform_points(self.centre_local(obj))[0]
        contact, _ = self.translation_contact(poly, c, u, stroke, self.yaw_error(pose))
        return contact

    def translation_contact(self, poly: np.ndarray, c: np.ndarray, u_des: np.ndarray, stroke: Stroke,
                             dyaw: float) -> tuple[np.ndarray, np.ndarray]:
        """Contact (2,) and push direction (2,), table frame, for a translation towards ``u_des``.

        With a face: the direction is kept within ``push_cone_rad`` of the face's inward normal and the
        contact is where the line of pushing through the centre of friction ``c`` (2,) crosses the face, shifted along it
        by ``-steer_m_per_rad() * dyaw`` (a push right of the centre turns the object CCW) and kept 1.5 cm
        from its corners. Round outlines: the ray through ``c`` (see :meth:`steered_contact`)."""
        cfg = self.config
        if stroke.face is None:
            u = clamp_to_face(poly, c, u_des, cfg.push_cone_rad)
            return self.steered_contact(poly, c, u, dyaw if stroke.sign else 0.0), u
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
            s_along += -self.steer_m_per_rad() * dyaw * math.copysign(1.0, float(left @ e))
        margin = min(0.015, length / 4)
        s_along = float(np.clip(s_along, margin, length - margin))
        return p0 + s_along * e, u

    def steered_contact(self, poly: np.ndarray, c: np.ndarray, u: np.ndarray, dyaw: float) -> np.ndarray:
        """Translation contact (2,), table frame: on the line through the centre of friction ``c`` along ``u``, shifted
        sideways by ``-steer_m_per_rad() * dyaw`` (at most ``yaw_steer_max_frac`` of the half-width) so
        the push also turns the object by ``dyaw`` (rad; a push right of the centre turns it CCW)."""
        left = np.array([-u[1], u[0]])
        shift = -self.steer_m_per_rad() * dyaw
        frac = self.config.yaw_steer_max_frac
        shift = float(np.clip(shift, -frac * ray_exit_distance(poly, c, -left), frac * ray_exit_distance(poly, c, left)))
        origin = c + shift * left
        return origin - u * ray_exit_distance(poly, origin, -u)


def heading_quat(psi: float) -> np.ndarray:
    """Wrist quaternion with the fingers down and the palmar side facing heading ``psi`` (rad)."""
    return quat_mul(np.array([math.cos(psi / 2), 0.0, 0.0, math.sin(psi / 2)]), allegro.FINGERS_DOWN_QUAT)


def unit(v: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-12 else np.array([1.0, 0.0])


def angle(v: np.ndarray) -> float:
    return math.atan2(float(v[1]), float(v[0]))

"""The geometry of moves on a table: what an object and the hand pushing it sweep, when an object is at
its target, and the moves a plan is made of (:class:`Move`).

A move pushes one object straight from where it is to a pose, turning on the way. Its **corridor**
(:func:`corridor`) is the convex hull of the object's outline along the way and of the hand's footprint:
a ``HAND_WIDTH_M`` x ``HAND_DEPTH_M`` box behind the pushed face at both ends, and room beside the object
while it turns (:func:`hand_points`). Another object inside a corridor (grown by a clearance) would be
pushed too.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from hardware.errors import DexMoveError
from hardware.geometry import Pose2D, wrap_angle
from hardware.scene import Scene
from hardware.scene.polygon import convex_hull_2d, polygon_distance
from hardware.scene.schema import CylinderObject

from .placement import PlacementConfig, on_table, path_blockers

__all__ = ["HAND_DEPTH_M", "HAND_WIDTH_M", "TIGHT_HAND", "HandModel", "Move", "MoveKind", "PlannerConfig", "PlanningError", "TURN_MARGIN_M",
           "corridor", "hand_points", "is_done", "outlines", "turn_via_spot", "yaw_symmetric"]

MoveKind = Literal["place", "via", "park"]
"""``place``: an object to its target; ``via``: to a point on a detour; ``park``: out of the way."""


class PlanningError(DexMoveError):
    """No order of moves reaches the targets without pushing objects through each other: the task could not
    be done (the CLI exits 1), though nothing was wrong with the command."""


HAND_WIDTH_M = 0.10
"""Width (m) of the fingertip row behind a pushed face: the Allegro's index-to-ring span plus the links."""
HAND_DEPTH_M = 0.03
"""How far (m) the fingertips and their links reach behind the pushed face, at the height of the objects."""
TURN_MARGIN_M = 0.02
"""Room (m) the fingers take beside an object that turns (they hold its sides)."""


@dataclass(frozen=True)
class HandModel:
    """The hand's footprint on the table while it pushes (m): a ``width_m`` x ``depth_m`` box behind the pushed
    face, and ``turn_margin_m`` around an object it turns."""

    width_m: float = HAND_WIDTH_M
    depth_m: float = HAND_DEPTH_M
    turn_margin_m: float = TURN_MARGIN_M


TIGHT_HAND = HandModel(width_m=0.06, depth_m=0.02, turn_margin_m=0.015)
"""Two fingertips side by side: what the planner falls back to when no plan leaves room for the whole hand."""


@dataclass(frozen=True)
class PlannerConfig:
    clearance_m: float = 0.01
    """Gap kept between a moving object's corridor (its swept outline and the hand's) and the others, m."""
    hand: bool = True
    """Corridors include the hand's footprint behind the object while it pushes and beside it while it turns
    (``hand_model``)."""
    hand_model: HandModel = field(default_factory=HandModel)
    tight_hand: HandModel | None = TIGHT_HAND
    """The smaller hand footprint a second search uses when none leaves room for ``hand_model``; None: skip."""
    bare_fallback: bool = True
    """When no plan leaves room even for ``tight_hand``, a last search with the objects' outlines alone (the
    hand may nudge a neighbour: the executor watches every object and puts a disturbed one back)."""

    @property
    def hand_shape(self) -> HandModel | None:
        """The hand footprint corridors include (None without ``hand``)."""
        return self.hand_model if self.hand else None
    done_pos_m: float = 0.01
    """An object within this distance (m) and ``done_yaw_rad`` of its target needs no move."""
    done_yaw_rad: float = math.radians(3.0)
    park_step_m: float = 0.04
    """Grid step of the parking-spot search, m."""
    park_max_radius_m: float = 0.7
    """How far (m) from where it stands an object may be parked."""
    park_candidates: int = 2
    """Parking spots the planner tries per object in the way."""
    search_nodes: int = 60
    """Plan states the planner expands before it gives up (each tries every move from that state)."""
    max_plan_moves: int = 24
    """Longest plan considered."""
    placement: PlacementConfig = field(default_factory=lambda: PlacementConfig(gap_m=0.02))
    detours: bool = True
    """Route around objects in the way with a grid search (:mod:`tasks.routing`) before parking anything."""
    move_bystanders: bool = True
    """When nothing else works, park an object without a target that is in the way, and put it back after."""
    turn_via: bool = True
    """Turn a long object on the way (:func:`turn_via_spot`) instead of in place."""
    turn_via_min_rad: float = math.radians(30.0)
    """A turn at least this large (rad) over less than ``turn_via_max_distance_m`` counts as in place."""
    turn_via_max_distance_m: float = 0.1
    turn_via_min_length_m: float = 0.16
    """Only objects whose footprint is at least this long (m) turn on the way."""
    turn_via_legs_m: tuple[float, ...] = (0.2, 0.15)
    """Distances (m) from the start tried for the via point, longest first."""
    max_detour_legs: int = 6
    """A detour of more straight pushes than this is not taken (parking is shorter and safer then)."""
    apart_m: float = 0.06
    """A neighbour a skill found no room for its hand beside (``plan_all(apart=...)``) blocks the object's
    moves whose corridor comes within this much (m) of it: about the hand's reach beyond the fingertips."""
    restore_slack_m: float = 0.015
    """An object going back where it was may end up to this far (m) from there when another object now stands
    too close to the exact spot (pushes land within a few centimetres)."""
    via_clearance_m: float = 0.04
    """Room (m) a detour's via point keeps from the others, so the hand can push on from it."""
    turn_via_clearance_m: float = 0.03
    """Gap (m) the two legs' corridors keep from the other objects (room for the fingers)."""


@dataclass(frozen=True)
class Move:
    """One step of a plan: ``object`` to ``target`` (m, rad); ``kind`` ``place`` (its final target),
    ``via`` (a waypoint of a detour) or ``park`` (a temporary spot), and why."""

    object: str
    target: Pose2D
    kind: MoveKind
    reason: str = ""
    home: Pose2D | None = None
    """For a bystander parked out of the way: where it must go back to (the caller adds it as a target)."""

    def to_dict(self) -> dict:
        return {"object": self.object, "x": round(self.target.x, 4), "y": round(self.target.y, 4),
                "yaw_deg": round(math.degrees(self.target.yaw), 2), "kind": self.kind, "reason": self.reason}


def yaw_symmetric(scene: Scene, name: str) -> bool:
    """Whether the object's yaw does not matter (an upright cylinder)."""
    return isinstance(scene.object(name), CylinderObject)


def is_done(scene: Scene, name: str, pose: Pose2D, target: Pose2D, cfg: PlannerConfig) -> bool:
    yaw_ok = yaw_symmetric(scene, name) or abs(wrap_angle(pose.yaw - target.yaw)) <= cfg.done_yaw_rad
    return pose.distance_to(target) <= cfg.done_pos_m and yaw_ok


def corridor(scene: Scene, name: str, start: Pose2D, target: Pose2D, samples: int = 5,
             hand: HandModel | bool | None = True) -> np.ndarray:
    """Convex outline (K, 2) swept by ``name`` moving straight from ``start`` to ``target`` while turning,
    and with ``hand`` (True: the default :class:`HandModel`; False or None: none) by the hand that pushes it
    (:func:`hand_points`)."""
    local = scene.object(name).local_footprint()
    dyaw = 0.0 if yaw_symmetric(scene, name) else wrap_angle(target.yaw - start.yaw)
    pts = []
    for t in np.linspace(0.0, 1.0, samples if abs(dyaw) > 1e-6 else 2):
        p = Pose2D(start.x + t * (target.x - start.x), start.y + t * (target.y - start.y), start.yaw + t * dyaw)
        pts.append(p.transform_points(local))
    if hand:
        pts += hand_points(local, start, target, dyaw, HandModel() if hand is True else hand)
    pts = np.concatenate(pts)
    try:
        return pts[ConvexHull(pts).vertices]  # counter-clockwise
    except QhullError:  # degenerate (no motion along a flat outline): the slower exact hull
        return convex_hull_2d(pts)


def hand_points(local: np.ndarray, start: Pose2D, target: Pose2D, dyaw: float,
                hand: HandModel | None = None) -> list[np.ndarray]:
    """Where the hand is while the object with outline ``local`` (K, 2, object frame) goes from ``start``
    to ``target``: a ``hand.width_m`` x ``hand.depth_m`` box behind its trailing face at both ends of a
    push, and for a turn its outline grown by ``hand.turn_margin_m`` at both ends. Corner points, table frame."""
    hand = hand or HandModel()
    width, depth = hand.width_m, hand.depth_m
    out = []
    d = np.array([target.x - start.x, target.y - start.y])
    dist = float(np.linalg.norm(d))
    if dist > 0.01:
        u = d / dist
        v = np.array([-u[1], u[0]])
        for pose in (start, Pose2D(target.x, target.y, start.yaw + dyaw)):
            outline = pose.transform_points(local)
            back = float(np.min(outline @ u))
            c = float(pose.xy @ v)
            corners = [(back - depth, c - width / 2), (back - depth, c + width / 2),
                       (back, c - width / 2), (back, c + width / 2)]
            out.append(np.array([a * u + b * v for a, b in corners]))
    if abs(dyaw) > math.radians(10.0):
        for pose in (start, Pose2D(target.x, target.y, start.yaw + dyaw)):
            outline = pose.transform_points(local)
            r = outline - pose.xy
            n = np.maximum(np.linalg.norm(r, axis=1, keepdims=True), 1e-9)
            out.append(outline + r / n * hand.turn_margin_m)
    return out


def outlines(scene: Scene, poses: Mapping[str, Pose2D], skip: str) -> dict[str, np.ndarray]:
    return {n: scene.object(n).footprint(p) for n, p in poses.items() if n != skip}


def turn_via_spot(scene: Scene, name: str, poses: Mapping[str, Pose2D], target: Pose2D,
                  cfg: PlannerConfig) -> Pose2D | None:
    """A via point for turning a long object on the way, or None when its move is not an in-place turn or
    no via point is clear.

    A long object (keyboard, book) turned far over a short distance must be orbited by the fingers and
    slips off (on the benchmark's lone-object trials of the keyboard and book, 30-90 deg turns over
    < 15 cm succeeded 19 of 48 times, over 30-45 cm 25 of 25); the DexMove skill swings such goals out
    itself (``skills.dexmove.swing``) but not when other objects lie near its two legs, as on a crowded desk. The
    planner then looks further: a point ``turn_via_legs_m`` from the start in one of 24 directions, at
    the start's yaw plus half the turn, on the table, whose two legs (start to it, it to the target)
    sweep corridors ``turn_via_clearance_m`` clear of every other object. Among the clear points of the
    longest leg that has any, the one farthest from the other objects."""
    obj = scene.object(name)
    start = poses[name]
    dyaw = wrap_angle(target.yaw - start.yaw)
    if yaw_symmetric(scene, name) or abs(dyaw) < cfg.turn_via_min_rad or \
            start.distance_to(target) >= cfg.turn_via_max_distance_m:
        return None
    local = obj.local_footprint()
    if float(np.ptp(local, axis=0).max()) < cfg.turn_via_min_length_m:
        return None
    others = outlines(scene, poses, name)
    here = obj.footprint(start)
    for leg in cfg.turn_via_legs_m:
        best: tuple[float, Pose2D] | None = None
        for a in np.linspace(0.0, 2.0 * math.pi, 24, endpoint=False):
            spot = Pose2D(start.x + leg * math.cos(a), start.y + leg * math.sin(a), start.yaw + dyaw / 2.0)
            outline = obj.footprint(spot)
            if not on_table(scene, outline, cfg.placement.table_margin_m):
                continue
            if path_blockers(corridor(scene, name, start, spot, hand=cfg.hand_shape), here, others, cfg.turn_via_clearance_m) or \
                    path_blockers(corridor(scene, name, spot, target, hand=cfg.hand_shape), outline, others, cfg.turn_via_clearance_m):
                continue
            room = min((polygon_distance(outline, o) for o in others.values()), default=math.inf)
            if best is None or room > best[0] + 1e-9:
                best = (room, spot)
        if best is not None:
            return best[1]
    return None


"""Order the moves of a multi-object task so that no object is pushed through another.

Given the current poses and a target per object, :func:`next_move` picks what to do next:

1. a **direct** move of a pending object whose *swept corridor* (the convex hull of its outline at the
   start, at the target and at intermediate poses, grown by ``clearance_m``) touches no other object
   where it is now (an object that already stands that close to another - pushes land within a
   centimetre, and a neighbour's push can nudge it - may move away from it or along it, not into it:
   :func:`~tasks.placement.path_blockers`); among those, the first in the targets' order. Occupied
   targets are thereby freed first: an object whose target is covered by another waits until that one
   has left. A long object turned far over a short distance is instead sent to a **turn via** point
   first (:func:`turn_via_spot`): it turns half-way while travelling there and the rest on its way back.
2. otherwise a **via** move: the first leg of a detour found by a grid search around the objects in the
   way (:mod:`tasks.routing`), when the target itself is free;
3. otherwise a **park** move: an object goes to a temporary spot - free, on the table, off every other
   pending object's target and path, reachable by a clear corridor - preferring objects that sit on someone
   else's target (this breaks cycles such as a swap) and spots from which their own target is reachable
   past the objects that stay (a detour around a fixed obstacle).
4. otherwise (``move_bystanders``) an object without a target that is in the way is parked and gets its
   old pose as a target, so it is put back afterwards;
5. if nothing works, :class:`PlanningError` names each pending object and what is in its way.

The executor calls :func:`next_move` again after every move with the tracked poses, so an object that
drifted is planned from where it really is (re-planning). :func:`plan_all` simulates the whole sequence
(assuming every move lands exactly) to show and validate a plan before anything moves.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from hardware.errors import ConfigError
from hardware.geometry import Pose2D
from hardware.scene import Scene
from hardware.scene.polygon import convex_hull_2d, polygon_distance
from hardware.scene.schema import CylinderObject
from skills.move_goal import wrap_angle as wrap

from .placement import PlacementConfig, _offsets, blockers, on_table, path_blockers
from .routing import route

__all__ = ["Move", "MoveKind", "PlannerConfig", "PlanningError", "corridor", "is_done", "next_move", "plan_all",
           "turn_via_spot"]


MoveKind = Literal["place", "via", "park"]
"""``place``: an object to its target; ``via``: to a point on a detour; ``park``: out of the way."""


class PlanningError(ConfigError):
    """No order of moves reaches the targets without pushing objects through each other."""


@dataclass(frozen=True)
class PlannerConfig:
    clearance_m: float = 0.01
    """Gap kept between a moving object's corridor and the others, m."""
    done_pos_m: float = 0.01
    """An object within this distance (m) and ``done_yaw_rad`` of its target needs no move."""
    done_yaw_rad: float = math.radians(3.0)
    park_step_m: float = 0.04
    """Grid step of the parking-spot search, m."""
    park_max_radius_m: float = 0.45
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
    yaw_ok = yaw_symmetric(scene, name) or abs(wrap(pose.yaw - target.yaw)) <= cfg.done_yaw_rad
    return pose.distance_to(target) <= cfg.done_pos_m and yaw_ok


def corridor(scene: Scene, name: str, start: Pose2D, target: Pose2D, samples: int = 5) -> np.ndarray:
    """Convex outline (K, 2) swept by ``name`` moving straight from ``start`` to ``target`` while turning."""
    local = scene.object(name).local_footprint()
    dyaw = 0.0 if yaw_symmetric(scene, name) else wrap(target.yaw - start.yaw)
    pts = []
    for t in np.linspace(0.0, 1.0, samples if abs(dyaw) > 1e-6 else 2):
        p = Pose2D(start.x + t * (target.x - start.x), start.y + t * (target.y - start.y), start.yaw + t * dyaw)
        pts.append(p.transform_points(local))
    pts = np.concatenate(pts)
    try:
        return pts[ConvexHull(pts).vertices]  # counter-clockwise
    except QhullError:  # degenerate (no motion along a flat outline): the slower exact hull
        return convex_hull_2d(pts)


def _outlines(scene: Scene, poses: Mapping[str, Pose2D], skip: str) -> dict[str, np.ndarray]:
    return {n: scene.object(n).footprint(p) for n, p in poses.items() if n != skip}


def next_move(scene: Scene, poses: Mapping[str, Pose2D], targets: Mapping[str, Pose2D],
              cfg: PlannerConfig | None = None) -> Move | None:
    """The next move towards ``targets`` from ``poses`` (every object's current pose), or None when done."""
    cfg = cfg or PlannerConfig()
    pending = [n for n, t in targets.items() if not is_done(scene, n, poses[n], t, cfg)]
    if not pending:
        return None
    blocked: dict[str, list[str]] = {}
    for name in pending:
        hit = path_blockers(corridor(scene, name, poses[name], targets[name]),
                            scene.object(name).footprint(poses[name]), _outlines(scene, poses, name), cfg.clearance_m)
        if not hit:
            via = turn_via_spot(scene, name, poses, targets[name], cfg) if cfg.turn_via else None
            if via is not None:
                turn = math.degrees(abs(wrap(targets[name].yaw - poses[name].yaw)))
                return Move(name, via, "via", f"turning {turn:.0f} deg on the way rather than in place")
            return Move(name, targets[name], "place", "path clear")
        blocked[name] = hit
    target_outlines = {n: scene.object(n).footprint(targets[n]) for n in pending}
    if cfg.detours:
        for name in pending:
            target_free = not blockers(target_outlines[name], _outlines(scene, poses, name), 0.0)
            if not target_free:
                continue
            via = route(scene, name, poses[name], targets[name], _outlines(scene, poses, name),
                        lambda n, a, b: corridor(scene, n, a, b), cfg.clearance_m, cfg.placement.table_margin_m)
            if via is not None and len(via) > 1:
                return Move(name, via[0], "via", f"detour around {', '.join(blocked[name])} "
                                                 f"({len(via) - 1} more segment(s) to go)")

    def in_the_way(name: str) -> bool:
        """Whether ``name`` sits on another pending object's target or path."""
        own = scene.object(name).footprint(poses[name])
        return any(name in hit for k, hit in blocked.items() if k != name) or bool(
            blockers(own, {k: v for k, v in target_outlines.items() if k != name}, 0.0))

    order = sorted(pending, key=lambda n: (not in_the_way(n), pending.index(n)))
    for name in order:
        spot = _parking_spot(scene, name, poses, targets, pending, target_outlines, cfg, in_the_way(name))
        if spot is not None:
            why = ", ".join(blocked[name])
            return Move(name, spot, "park", f"its way to its target is blocked by {why}; parking it")
    if cfg.move_bystanders:
        for name in pending:
            for other in blocked[name]:
                if other in targets:
                    continue
                with_home = {**targets, other: poses[other]}
                spot = _parking_spot(scene, other, poses, with_home, pending, target_outlines, cfg, True, True)
                if spot is not None:
                    return Move(other, spot, "park", f"it blocks the way of {name}; parking it and putting it "
                                "back afterwards", home=poses[other])
    detail = "; ".join(f"{n} blocked by {', '.join(b)}" for n, b in blocked.items())
    raise PlanningError(f"no collision-free order of moves found: {detail}")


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
    dyaw = wrap(target.yaw - start.yaw)
    if yaw_symmetric(scene, name) or abs(dyaw) < cfg.turn_via_min_rad or \
            start.distance_to(target) >= cfg.turn_via_max_distance_m:
        return None
    local = obj.local_footprint()
    if float(np.ptp(local, axis=0).max()) < cfg.turn_via_min_length_m:
        return None
    others = _outlines(scene, poses, name)
    here = obj.footprint(start)
    for leg in cfg.turn_via_legs_m:
        best: tuple[float, Pose2D] | None = None
        for a in np.linspace(0.0, 2.0 * math.pi, 24, endpoint=False):
            spot = Pose2D(start.x + leg * math.cos(a), start.y + leg * math.sin(a), start.yaw + dyaw / 2.0)
            outline = obj.footprint(spot)
            if not on_table(scene, outline, cfg.placement.table_margin_m):
                continue
            if path_blockers(corridor(scene, name, start, spot), here, others, cfg.turn_via_clearance_m) or \
                    path_blockers(corridor(scene, name, spot, target), outline, others, cfg.turn_via_clearance_m):
                continue
            room = min((polygon_distance(outline, o) for o in others.values()), default=math.inf)
            if best is None or room > best[0] + 1e-9:
                best = (room, spot)
        if best is not None:
            return best[1]
    return None


def _parking_spot(scene: Scene, name: str, poses: Mapping[str, Pose2D], targets: Mapping[str, Pose2D],
                  pending: list[str], target_outlines: dict[str, np.ndarray], cfg: PlannerConfig,
                  frees_others: bool, returning: bool = False) -> Pose2D | None:
    """A temporary spot for ``name``; unless parking it frees someone else, only a spot from which its own
    target is reachable past the objects that stay (a detour) - a park that helps nobody is no progress."""
    obj = scene.object(name)
    start = poses[name]
    others_now = _outlines(scene, poses, name)
    others_targets = {f"target of {k}": v for k, v in target_outlines.items() if k != name}
    fixed = {n: o for n, o in others_now.items() if n not in pending}
    others_paths = {f"path of {k}": corridor(scene, k, poses[k], targets[k]) for k in pending if k != name}
    best: tuple[float, Pose2D] | None = None
    for dx, dy in _offsets(cfg.park_step_m, cfg.park_max_radius_m):
        spot = Pose2D(start.x + dx, start.y + dy, start.yaw)
        if math.hypot(dx, dy) < cfg.park_step_m:
            continue
        outline = obj.footprint(spot)
        if not on_table(scene, outline, cfg.placement.table_margin_m):
            continue
        if blockers(outline, others_now, cfg.placement.gap_m / 2) or blockers(outline, others_targets, 0.0):
            continue
        if blockers(outline, others_paths, cfg.clearance_m):
            continue
        if path_blockers(corridor(scene, name, start, spot), obj.footprint(start), others_now, cfg.clearance_m):
            continue
        onward = corridor(scene, name, spot, targets[name])
        onward_clear = not blockers(onward, fixed, cfg.clearance_m)
        if not (onward_clear or frees_others):
            continue
        if returning and (not onward_clear or blockers(onward, others_targets, cfg.clearance_m)):
            continue  # a bystander must be able to go back past the others' targets
        score = math.hypot(dx, dy) + spot.distance_to(targets[name]) + (0.0 if onward_clear else 10.0)
        if best is None or score < best[0] - 1e-9:
            best = (score, spot)
    return None if best is None else best[1]


def plan_all(scene: Scene, poses: Mapping[str, Pose2D], targets: Mapping[str, Pose2D],
             cfg: PlannerConfig | None = None, max_moves: int | None = None) -> list[Move]:
    """The whole sequence of moves, simulated assuming each lands exactly; PlanningError if it does not end."""
    cfg = cfg or PlannerConfig()
    current = dict(poses)
    limit = max_moves if max_moves is not None else 8 * len(targets) + 8
    moves: list[Move] = []
    while True:
        move = next_move(scene, current, targets, cfg)
        if move is None:
            return moves
        if len(moves) >= limit:
            raise PlanningError(f"the plan did not finish within {limit} moves: {[m.object for m in moves]}")
        moves.append(move)
        current[move.object] = move.target
        if move.home is not None:
            targets = {**targets, move.object: move.home}

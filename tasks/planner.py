"""Order the moves of a task so that no object is pushed through another: a search over plans.

Given every object's current pose and a target per object, :func:`plan_all` finds a short sequence of
:class:`~tasks.moves.Move`\\ s that brings each object to its target, each move's corridor (the outline the
object and the hand sweep, :func:`tasks.moves.corridor`) clear of the other objects where they stand at
that point of the plan. The moves tried from a state, in this order:

1. **place** a pending object whose corridor to its target is clear (a long object turned far over a short
   distance goes through a **turn via** point instead: it turns half-way while travelling);
2. **via**: the first leg of a detour around the objects in the way (:mod:`tasks.routing`), when the target
   itself is free - travelling at the start yaw, or turning first and travelling at the target yaw;
3. **park** an object that stands in some pending object's corridor or on its target - a pending one, or a
   bystander (an object without a target), which then gets its old pose as a target and is put back
   afterwards - at a free spot on the table off every pending target and corridor that it can reach.

The search is best-first on (moves so far + objects still away from their targets), over at most
``PlannerConfig.search_nodes`` states, and returns the plan with the fewest moves it finds. When no plan
exists within that budget, :class:`~tasks.moves.PlanningError` (the task could not be done: exit 1) names
each pending object, what blocks it, and what stopped the search (e.g. no free spot to park a blocker).

:func:`next_move` is the first move of the plan from the current poses. The executor follows a plan while
its next move still fits the tracked poses (:func:`move_is_clear`) and plans again from the tracked poses
otherwise, so an object that drifted is planned from where it really is.
"""

from __future__ import annotations

import heapq
import logging
import math
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field, replace

from hardware.geometry import Pose2D, wrap_angle
from hardware.scene import Scene
from hardware.scene.polygon import polygon_distance

from .moves import (
    HAND_DEPTH_M,
    HAND_WIDTH_M,
    TURN_MARGIN_M,
    Move,
    MoveKind,
    PlannerConfig,
    PlanningError,
    corridor,
    hand_points,
    is_done,
    outlines,
    turn_via_spot,
    yaw_symmetric,
)
from .placement import _offsets, blockers, on_table, path_blockers, target_key
from .routing import route

logger = logging.getLogger(__name__)

__all__ = ["HAND_DEPTH_M", "HAND_WIDTH_M", "Move", "MoveKind", "PlannerConfig", "PlanningError", "TURN_MARGIN_M",
           "corridor", "eased_home", "hand_points", "is_done", "move_is_clear", "next_move", "plan_all", "turn_via_spot", "yaw_symmetric"]


@dataclass(frozen=True)
class _State:
    poses: dict[str, Pose2D]
    targets: dict[str, Pose2D]
    moves: tuple[Move, ...] = ()
    homes: frozenset[str] = frozenset()
    """Bystanders parked by the plan: their target is where they were."""

    def key(self) -> tuple:
        return tuple(sorted((n, round(p.x, 2), round(p.y, 2), round(math.degrees(p.yaw) / 5)) for n, p in
                            self.poses.items())) + tuple(sorted(self.targets))

    def apply(self, move: Move) -> _State:
        poses = {**self.poses, move.object: move.target}
        targets, homes = self.targets, self.homes
        if move.home is not None:
            targets = {**targets, move.object: move.home}
            homes = homes | {move.object}
        return _State(poses, targets, (*self.moves, move), homes)


@dataclass
class _Search:
    """One search (see the module docstring); remembers why moves were impossible, for the refusal."""

    scene: Scene
    cfg: PlannerConfig
    fixed: frozenset[str] = frozenset()
    """Objects that must not be moved (toppled, given up): obstacles, never parked."""
    apart: Mapping[str, frozenset[str]] = field(default_factory=dict)
    """Object -> neighbours its moves keep ``cfg.apart_m`` from (a skill found no room for its hand there)."""
    blocked: dict[str, list[str]] = field(default_factory=dict)
    no_spot: set[str] = field(default_factory=set)
    _corridors: dict[tuple, object] = field(default_factory=dict)

    def corridor(self, name: str, a: Pose2D, b: Pose2D):
        """:func:`~tasks.moves.corridor` with this search's hand, remembered (states share many moves)."""
        key = (name, round(a.x, 4), round(a.y, 4), round(a.yaw, 4), round(b.x, 4), round(b.y, 4), round(b.yaw, 4))
        out = self._corridors.get(key)
        if out is None:
            out = self._corridors[key] = corridor(self.scene, name, a, b, hand=self.cfg.hand_shape)
        return out

    def pending(self, s: _State) -> list[str]:
        return [n for n, t in s.targets.items() if not is_done(self.scene, n, s.poses[n], t, self.cfg)]

    def cost(self, s: _State) -> int:
        return len(s.moves) + len(self.pending(s))

    def run(self, start: _State) -> list[Move]:
        if not self.pending(start):
            return []
        frontier = [(self.cost(start), 0, start)]
        seen = {start.key()}
        tie = 1
        for _ in range(self.cfg.search_nodes):
            if not frontier:
                break
            _, _, state = heapq.heappop(frontier)
            for chain in self.successors(state, first=not state.moves):
                child = state
                for move in chain:
                    child = child.apply(move)
                if not self.pending(child):
                    return list(child.moves)
                k = child.key()
                if k in seen or len(child.moves) >= self.cfg.max_plan_moves:
                    continue
                seen.add(k)
                heapq.heappush(frontier, (self.cost(child), tie, child))
                tie += 1
        raise PlanningError(self.refusal(start))

    def successors(self, s: _State, first: bool) -> Iterator[tuple[Move, ...]]:
        """The moves that may come next, each as a chain (a detour's legs go together)."""
        pending = self.pending(s)
        blocked: dict[str, list[str]] = {}
        places, returns = [], []
        goals_left = any(n not in s.homes for n in pending)
        for name in pending:
            hit = self.corridor_blockers(s, name, s.poses[name], s.targets[name])
            if not hit:  # a parked bystander goes back once no goal waits (it would only block again)
                (returns if name in s.homes and goals_left else places).append((self.place(s, name),))
            else:
                blocked[name] = hit
        if first:
            self.blocked = dict(blocked)
        if places:  # a clear move is never worse than a detour or a park: those wait until none is left
            yield from places
            return
        if self.cfg.detours:
            for name in blocked:
                legs = self.detour(s, name)
                if legs:
                    yield legs
        for who, parked_for in self.in_the_way(s, pending, blocked).items():
            if who in self.fixed or (who not in s.targets and not self.cfg.move_bystanders):
                continue
            spots = self.parking_spots(s, who, pending)
            if not spots and first:
                self.no_spot.add(who)
            for spot in spots:
                home = None if who in s.targets else s.poses[who]
                why = (f"it blocks {', '.join(parked_for)}; parking it" +
                       (" and putting it back afterwards" if home is not None else ""))
                yield (Move(who, spot, "park", why, home=home),)
        yield from returns

    def corridor_blockers(self, s: _State, name: str, a: Pose2D, b: Pose2D) -> list[str]:
        obj = self.scene.object(name)
        path = self.corridor(name, a, b)
        others = outlines(self.scene, s.poses, name)
        hit = path_blockers(path, obj.footprint(a), others, self.cfg.clearance_m)
        return hit + [n for n in sorted(self.apart.get(name, ())) if n in others and n not in hit
                      and polygon_distance(path, others[n]) < self.cfg.apart_m]

    def place(self, s: _State, name: str) -> Move:
        target = s.targets[name]
        via = turn_via_spot(self.scene, name, s.poses, target, self.cfg) if self.cfg.turn_via else None
        if via is not None:
            turn = math.degrees(abs(wrap_angle(target.yaw - s.poses[name].yaw)))
            return Move(name, via, "via", f"turning {turn:.0f} deg on the way rather than in place")
        why = "back where it was" if name in s.homes else "path clear"
        return Move(name, target, "place", why)

    def detour(self, s: _State, name: str) -> tuple[Move, ...]:
        """A routed detour to the (free) target, at the start yaw or the target yaw: its via legs then the
        place; empty when there is none. Via points that leave the hand room (``via_clearance_m``) are tried
        first, then any that keep ``clearance_m``."""
        obj = self.scene.object(name)
        others = outlines(self.scene, s.poses, name)
        target = s.targets[name]
        if blockers(obj.footprint(target), others, 0.0):
            return ()
        start = s.poses[name]
        starts = [start]
        if not yaw_symmetric(self.scene, name) and abs(wrap_angle(target.yaw - start.yaw)) > math.radians(10):
            turned = Pose2D(start.x, start.y, target.yaw)  # turn where it stands, then travel
            if not self.corridor_blockers(s, name, start, turned):
                starts.append(turned)
        around = ", ".join(self.blocked.get(name, []) or ["the others"])
        gaps = dict.fromkeys((self.cfg.via_clearance_m, self.cfg.clearance_m))  # roomy first, then tight
        for gap, a in ((g, a) for g in gaps for a in starts):
            legs = route(self.scene, name, a, target, others,
                         self.corridor, self.cfg.clearance_m,
                         self.cfg.placement.table_margin_m, via_clearance_m=gap)
            if legs is not None and 1 < len(legs) <= self.cfg.max_detour_legs:
                points = ([] if a is start else [a]) + legs[:-1]
                vias = tuple(Move(name, p, "via", f"detour around {around}") for p in points)
                return (*vias, Move(name, target, "place", "back where it was" if name in s.homes else "path clear"))
        return ()

    def in_the_way(self, s: _State, pending: list[str], blocked: dict[str, list[str]]) -> dict[str, list[str]]:
        """Objects standing in a pending object's corridor or on its target -> whom they block."""
        out: dict[str, list[str]] = {}
        for name, hit in blocked.items():
            for other in hit:
                out.setdefault(other, []).append(name)
        for name in pending:
            target = self.scene.object(name).footprint(s.targets[name])
            for other in blockers(target, outlines(self.scene, s.poses, name), 0.0):
                out.setdefault(other, [])
                if name not in out[other]:
                    out[other].append(name)
        return out

    def parking_spots(self, s: _State, name: str, pending: list[str]) -> list[Pose2D]:
        """Up to ``park_candidates`` free spots for ``name``: on the table, clear of the others, off every other
        pending object's target and corridor (``apart_m`` from those of objects kept apart from it),
        reachable by a clear corridor; those with a clear way on to
        where ``name`` goes afterwards (its target, or back home for a bystander) past where the others will
        be first, then nearest first (for a pending object, nearest to its way)."""
        cfg, obj = self.cfg, self.scene.object(name)
        start = s.poses[name]
        others = outlines(self.scene, s.poses, name)
        targets = {target_key(k): self.scene.object(k).footprint(s.targets[k]) for k in s.targets if k != name}
        paths = {f"path of {k}": self.corridor(k, s.poses[k], s.targets[k])
                 for k in pending if k != name}
        roomy = [self.corridor(k, s.poses[k], s.targets[k]) for k in pending
                 if k != name and name in self.apart.get(k, ())]  # their hand needs room beside this one
        staying = {k: o for k, o in others.items() if k not in pending}
        later = {**staying, **targets}  # the table once the others are placed
        here = obj.footprint(start)
        goal = s.targets.get(name, start)  # a bystander goes back where it stands
        found: list[tuple[bool, float, Pose2D]] = []
        for dx, dy in _offsets(cfg.park_step_m, cfg.park_max_radius_m):
            if math.hypot(dx, dy) < cfg.park_step_m:
                continue
            spot = Pose2D(start.x + dx, start.y + dy, start.yaw)
            outline = obj.footprint(spot)
            if not on_table(self.scene, outline, cfg.placement.table_margin_m):
                continue
            if blockers(outline, others, cfg.placement.gap_m / 2) or blockers(outline, targets, cfg.placement.gap_m / 2):
                continue
            if blockers(outline, paths, cfg.clearance_m) or any(polygon_distance(outline, r) < cfg.apart_m
                                                                 for r in roomy):
                continue
            if path_blockers(self.corridor(name, start, spot), here, others, cfg.clearance_m):
                continue
            way_on = self.corridor(name, spot, goal)
            shut = bool(path_blockers(way_on, outline, later, cfg.clearance_m))
            score = math.hypot(dx, dy) + (spot.distance_to(goal) if name in s.targets else 0.0)
            found.append((shut, score, spot))
            enough = sum(not f[0] for f in found) >= cfg.park_candidates
            if (enough and len(found) >= 4 * cfg.park_candidates) or len(found) >= 16 * cfg.park_candidates:
                break
        found.sort(key=lambda t: (t[0], t[1]))
        return [p for _, _, p in found[: cfg.park_candidates]]

    def refusal(self, start: _State) -> str:
        detail = "; ".join(f"{n} blocked by {', '.join(b)}" for n, b in self.blocked.items()) or "no order found"
        why = ""
        if self.no_spot:
            why = f"; no free spot to park {', '.join(sorted(self.no_spot))} out of the way"
        return (f"no collision-free order of moves found within {self.cfg.search_nodes} planning steps: "
                f"{detail}{why}")


def plan_all(scene: Scene, poses: Mapping[str, Pose2D], targets: Mapping[str, Pose2D],
             cfg: PlannerConfig | None = None, fixed: Iterable[str] = (),
             apart: Mapping[str, Iterable[str]] | None = None) -> list[Move]:
    """The moves that bring every object of ``targets`` to its target from ``poses``, simulated assuming each
    lands exactly; PlanningError when none is found (nothing has moved). Objects in ``fixed`` (toppled, given
    up) stay where they are: obstacles, never parked. The moves of an object in ``apart`` keep
    ``cfg.apart_m`` from the neighbours listed for it (a skill found no room for its hand beside them: they
    are parked first, or the object goes round them). When no plan leaves room for the whole hand, a second
    search allows ``cfg.tight_hand`` (two fingertips) and a third the objects' outlines
    alone (``cfg.bare_fallback``) before refusing with the first search's reasons."""
    cfg = cfg or PlannerConfig()
    start = _State(dict(poses), dict(targets))
    fixed = frozenset(fixed)
    keep = {n: frozenset(v) for n, v in (apart or {}).items()}
    fallbacks = []
    if cfg.hand and cfg.tight_hand is not None:
        fallbacks.append(("two fingertips", replace(cfg, hand_model=cfg.tight_hand)))
    if cfg.hand and cfg.bare_fallback:
        fallbacks.append(("the objects' outlines alone", replace(cfg, hand=False)))
    try:
        return _Search(scene, cfg, fixed, keep).run(start)
    except PlanningError as first:
        for what, looser in fallbacks:
            try:
                plan = _Search(scene, looser, fixed, keep).run(start)
            except PlanningError:
                continue
            logger.info("no plan leaves room for the whole hand; planned with %s", what)
            return plan
        raise first


def move_is_clear(scene: Scene, poses: Mapping[str, Pose2D], move: Move, cfg: PlannerConfig | None = None) -> bool:
    """Whether ``move``'s corridor from its object's pose in ``poses`` is clear of the others there."""
    cfg = cfg or PlannerConfig()
    obj, start = scene.object(move.object), poses[move.object]
    # the plan may have needed a fallback's looser footprint: check with the loosest one the planner may use
    hand = None if not cfg.hand or cfg.bare_fallback else (cfg.tight_hand or cfg.hand_model)
    return not path_blockers(corridor(scene, move.object, start, move.target, hand=hand), obj.footprint(start),
                             outlines(scene, poses, move.object), cfg.clearance_m)


def eased_home(scene: Scene, poses: Mapping[str, Pose2D], name: str, home: Pose2D,
               cfg: PlannerConfig | None = None) -> Pose2D:
    """Where ``name`` goes back to: ``home``, or when another object now stands within the clearance of it,
    the nearest spot within ``cfg.restore_slack_m`` that keeps the clearance (``home`` if there is none)."""
    cfg = cfg or PlannerConfig()
    obj = scene.object(name)
    others = outlines(scene, poses, name)
    if not blockers(obj.footprint(home), others, cfg.clearance_m):
        return home
    for dx, dy in _offsets(0.005, cfg.restore_slack_m):
        spot = Pose2D(home.x + dx, home.y + dy, home.yaw)
        outline = obj.footprint(spot)
        if on_table(scene, outline, cfg.placement.table_margin_m) and not blockers(outline, others, cfg.clearance_m):
            return spot
    return home


def next_move(scene: Scene, poses: Mapping[str, Pose2D], targets: Mapping[str, Pose2D],
              cfg: PlannerConfig | None = None) -> Move | None:
    """The next move towards ``targets`` from ``poses`` (every object's current pose), or None when done."""
    plan = plan_all(scene, poses, targets, cfg)
    return plan[0] if plan else None

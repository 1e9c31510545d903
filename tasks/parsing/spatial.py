"""Spatial targets: regions, sides of other objects, "between", displacements, rotations, facing, "back".

Directions are the robot's (table frame): **forward / away / behind** = +x (away from the robot),
**back / backward / toward me / in front of** = -x, **left** = +y, **right** = -y. "To the left of the
keyboard" puts the object's outline beside the keyboard's on its +y side with a gap
(:class:`~tasks.placement.PlacementConfig`), sliding along that side to the free place nearest the
centre when the middle is taken. Angles are counter-clockwise seen from above unless "clockwise".

Every function returns a pose (m, rad) whose outline is on the table and clear of the other objects,
or raises :class:`~hardware.errors.ConfigError` saying what is in the way.
"""

from __future__ import annotations

import math

import numpy as np

from hardware.errors import ConfigError
from hardware.geometry import Pose2D
from hardware.scene import Person, Region
from hardware.scene.schema import ObjectBase

from ..goals import ClarificationError, SceneState
from ..placement import PlacementConfig, blockers, extents, find_free_spot, on_table, region_slot, target_key

__all__ = [
    "NUMBER_WORDS",
    "SIDES",
    "beside",
    "between",
    "check_free",
    "displaced",
    "facing",
    "find_person",
    "find_region",
    "obstacles",
]

NUMBER_WORDS = {"one": 1, "two": 2, "three": 3, "four": 4, "five": 5, "six": 6, "seven": 7, "eight": 8, "nine": 9,
                "first": 1, "second": 2, "third": 3, "fourth": 4, "fifth": 5, "1st": 1, "2nd": 2, "3rd": 3}
SIDES = {"left": (0.0, 1.0), "right": (0.0, -1.0), "behind": (1.0, 0.0), "front": (-1.0, 0.0)}
"""Unit directions (table frame) of "left of", "right of", "behind", "in front of"."""


def obstacles(state: SceneState, moving: str, reserved: dict[str, np.ndarray] | None = None) -> dict[str, np.ndarray]:
    """Outlines of everything but ``moving`` at their current poses, plus the ``reserved`` targets
    (but not ``moving``'s own earlier target, which it leaves)."""
    out = {n: state.footprint(n) for n in state.scene.object_names if n != moving}
    out.update({k: v for k, v in (reserved or {}).items() if k != target_key(moving)})
    return out


def check_free(state: SceneState, obj: ObjectBase, pose: Pose2D, cfg: PlacementConfig, what: str,
               reserved: dict[str, np.ndarray] | None = None) -> Pose2D:
    """``pose`` if ``obj`` fits there; ConfigError naming what is in the way otherwise."""
    outline = obj.footprint(pose)
    if not on_table(state.scene, outline, cfg.table_margin_m):
        hx, hy = state.scene.table.half_extents
        raise ConfigError(f"{what}: {obj.name!r} at ({pose.x:.3f}, {pose.y:.3f}) m would leave the table "
                          f"(it spans +-{hx:.2f} x +-{hy:.2f} m)")
    hit = blockers(outline, obstacles(state, obj.name, reserved), cfg.gap_m / 4)
    if hit:
        raise ConfigError(f"{what}: {obj.name!r} at ({pose.x:.3f}, {pose.y:.3f}) m would overlap "
                          f"{', '.join(sorted(h for h in hit))}")
    return pose


TURN_SHIFT_M = 0.08
"""How far (m) an object turned in place may be slid to turn clear of its neighbours."""


def turn_in_place(state: SceneState, obj: ObjectBase, pose: Pose2D, cfg: PlacementConfig, what: str,
                  reserved: dict[str, np.ndarray] | None = None) -> tuple[Pose2D, str]:
    """``pose`` (the object turned where it stands) if it fits there, else the nearest pose within
    ``TURN_SHIFT_M`` where the turned outline fits, with a note saying so; ConfigError when none does."""
    others = obstacles(state, obj.name, reserved)
    outline = obj.footprint(pose)
    if on_table(state.scene, outline, cfg.table_margin_m) and not blockers(outline, others, cfg.gap_m / 4):
        return pose, ""
    hit = sorted(blockers(outline, others, cfg.gap_m / 4))
    tight = PlacementConfig(gap_m=cfg.gap_m / 2, table_margin_m=cfg.table_margin_m, search_step_m=0.01)
    spot = find_free_spot(state.scene, obj.local_footprint(), pose, others, tight, max_radius_m=TURN_SHIFT_M)
    if spot is None:
        raise ConfigError(f"{what}: no room to turn {obj.name!r} where it stands: turned, it would overlap "
                          f"{', '.join(hit) or 'the table edge'}, and no spot within {TURN_SHIFT_M * 100:.0f} cm is free")
    shift = spot.distance_to(pose)
    return spot, f", shifted {shift * 100:.0f} cm to turn clear of {', '.join(hit) or 'the table edge'}"


def find_region(state: SceneState, words: str) -> Region:
    """A region from "region 1", "region two", "the first region", "the tray"; clarifies otherwise."""
    regions = state.scene.regions
    names = [r.name for r in regions]
    if not regions:
        raise ClarificationError(f"scene {state.scene.name!r} has no regions", words, [])
    toks = [t for t in words.split() if t not in ("the", "a", "an")]
    number = next((NUMBER_WORDS.get(t, int(t) if t.isdigit() else None) for t in toks
                   if t in NUMBER_WORDS or t.isdigit()), None)
    text = " ".join(toks)
    for r in regions:
        if r.name.lower() == text or r.name.lower() in text:
            return r
    if number is not None:
        for r in regions:
            digits = [int(t) for t in r.name.split() if t.isdigit()]
            if digits and digits[-1] == number:
                return r
        numbered = [r for r in regions if any(t.isdigit() for t in r.name.split())]
        if not numbered and 1 <= number <= len(regions):
            return regions[number - 1]
    raise ClarificationError(f"which region is {words!r}? regions in scene {state.scene.name!r}: "
                             f"{', '.join(names)}", words, names)


def find_person(state: SceneState, words: str) -> Person:
    """A person by name, or "the person" / "me" / "someone" when there is exactly one."""
    people = state.scene.people
    names = [p.name for p in people]
    if not people:
        raise ClarificationError(f"scene {state.scene.name!r} has no people to hand things to", words, [])
    toks = {t.strip("'s") for t in words.split()}
    for p in people:
        if p.name.lower() in words or p.name.lower() in toks:
            return p
    if len(people) == 1:
        return people[0]
    raise ClarificationError(f"which person? candidates: {', '.join(names)}", words, names)


def region_target(state: SceneState, obj: ObjectBase, region: Region, cfg: PlacementConfig,
                  reserved: dict[str, np.ndarray] | None = None, yaw: float | None = None) -> Pose2D:
    """A free pose for ``obj`` in ``region`` (keeping its yaw unless ``yaw`` is given)."""
    yaw = state.pose(obj.name).yaw if yaw is None else yaw
    spot = region_slot(state.scene, region, obj.local_footprint(), yaw, obstacles(state, obj.name, reserved), cfg)
    if spot is None:
        raise ConfigError(f"region {region.name!r} has no free place for {obj.name!r}")
    return spot


def beside(state: SceneState, obj: ObjectBase, ref: ObjectBase, side: str, cfg: PlacementConfig,
           reserved: dict[str, np.ndarray] | None = None) -> Pose2D:
    """``obj`` on ``side`` (left, right, behind, front, or next: the free side nearest ``obj``) of ``ref``."""
    if ref.name == obj.name:
        raise ConfigError(f"{obj.name!r} cannot be placed next to itself")
    cur = state.pose(obj.name)
    ref_pose = state.pose(ref.name)
    ref_ext = extents(state.footprint(ref.name))
    ref_c = (state.footprint(ref.name).max(0) + state.footprint(ref.name).min(0)) / 2
    own = obj.footprint(Pose2D(0.0, 0.0, cur.yaw))
    own_ext, own_c = extents(own), (own.max(0) + own.min(0)) / 2
    sides = [side] if side != "next" else sorted(
        SIDES, key=lambda s: -float(np.dot(SIDES[s], cur.xy - ref_pose.xy)))
    others = obstacles(state, obj.name, reserved)
    tried = []
    for s in sides:
        d = np.asarray(SIDES[s])
        along = np.array([d[1], -d[0]])
        offset = float(np.dot(np.abs(d), ref_ext + own_ext)) + cfg.gap_m
        base = ref_c + d * offset - own_c
        slide = float(np.dot(np.abs(along), ref_ext))
        steps = np.arange(0.0, slide + 1e-9, cfg.search_step_m / 2)
        for t in sorted(set(np.concatenate([steps, -steps]).round(6)), key=lambda v: (abs(v), v)):
            p = base + along * t
            pose = Pose2D(float(p[0]), float(p[1]), cur.yaw)
            outline = obj.footprint(pose)
            if on_table(state.scene, outline, cfg.table_margin_m) and not blockers(outline, others, cfg.gap_m / 4):
                return pose
        tried.append(s)
    where = "any side" if side == "next" else f"the {side} side"
    raise ConfigError(f"no free place for {obj.name!r} on {where} of {ref.name!r} (on the table and clear of "
                      "the other objects)")


def between(state: SceneState, obj: ObjectBase, a: ObjectBase, b: ObjectBase, cfg: PlacementConfig,
            reserved: dict[str, np.ndarray] | None = None) -> Pose2D:
    """``obj`` at the midpoint of ``a`` and ``b`` (or the free spot nearest it)."""
    pa, pb = state.pose(a.name), state.pose(b.name)
    cur = state.pose(obj.name)
    mid = Pose2D((pa.x + pb.x) / 2, (pa.y + pb.y) / 2, cur.yaw)
    spot = find_free_spot(state.scene, obj.local_footprint(), mid, obstacles(state, obj.name, reserved), cfg,
                          max_radius_m=0.5 * pa.distance_to(pb))
    if spot is None:
        raise ConfigError(f"no free place for {obj.name!r} between {a.name!r} and {b.name!r}")
    return spot


def displaced(state: SceneState, obj: ObjectBase, dx: float, dy: float, dyaw: float = 0.0) -> Pose2D:
    cur = state.pose(obj.name)
    return Pose2D(cur.x + dx, cur.y + dy, cur.yaw + dyaw)


def facing(state: SceneState, obj: ObjectBase, target_xy: np.ndarray, landmark_xy: np.ndarray | None = None) -> Pose2D:
    """``obj`` turned in place so that its front (+x, or the direction of ``landmark_xy`` in the object
    frame) points at ``target_xy`` (table frame, m)."""
    cur = state.pose(obj.name)
    bearing = math.atan2(target_xy[1] - cur.y, target_xy[0] - cur.x)
    local = 0.0 if landmark_xy is None else math.atan2(landmark_xy[1], landmark_xy[0])
    return Pose2D(cur.x, cur.y, bearing - local)

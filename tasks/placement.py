"""Where an object may go: on the table, clear of the other objects; free spots near a point or in a region.

Every check works on footprints (convex outlines seen from above, table frame, metres). ``others`` is a
mapping object name -> outline (K, 2) of the obstacles to keep clear of.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from hardware.geometry import Pose2D
from hardware.scene import Region, Scene
from hardware.scene.polygon import overlap_depth

__all__ = ["PlacementConfig", "blockers", "extents", "find_free_spot", "is_free", "on_table", "region_slot"]


@dataclass(frozen=True)
class PlacementConfig:
    """Clearances used when choosing targets."""

    gap_m: float = 0.02
    """Free space kept between a placed object and its neighbours (and "next to" offsets), m."""
    table_margin_m: float = 0.01
    """How far inside the table edge a target footprint must stay, m."""
    search_step_m: float = 0.02
    """Grid step of the free-spot search, m."""


def extents(outline: np.ndarray) -> np.ndarray:
    """Half sizes (2,) of the axis-aligned box around ``outline`` about its centre of the box, m."""
    return (outline.max(0) - outline.min(0)) / 2.0


def on_table(scene: Scene, outline: np.ndarray, margin_m: float = 0.0) -> bool:
    hx, hy = scene.table.half_extents - margin_m
    return bool(np.all(np.abs(outline[:, 0]) <= hx + 1e-9) and np.all(np.abs(outline[:, 1]) <= hy + 1e-9))


def _inflate(outline: np.ndarray, by_m: float) -> np.ndarray:
    """A convex outline pushed outwards by about ``by_m`` (scaled about its centroid)."""
    if by_m <= 0:
        return outline
    c = outline.mean(0)
    d = outline - c
    r = np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9)
    return c + d * (1.0 + by_m / r)


def blockers(outline: np.ndarray, others: Mapping[str, np.ndarray], gap_m: float = 0.0) -> list[str]:
    """Names of the obstacles that ``outline`` (grown by ``gap_m``) overlaps."""
    grown = _inflate(outline, gap_m)
    lo, hi = grown.min(0), grown.max(0)
    hits = []
    for name, other in others.items():
        olo, ohi = other.min(0), other.max(0)  # boxes apart: the outlines are too (cheap test first)
        if olo[0] > hi[0] or olo[1] > hi[1] or ohi[0] < lo[0] or ohi[1] < lo[1]:
            continue
        if overlap_depth(grown, other) > 1e-4:
            hits.append(name)
    return hits


def path_blockers(path: np.ndarray, start: np.ndarray, others: Mapping[str, np.ndarray], gap_m: float = 0.0,
                  tol_m: float = 1e-3) -> list[str]:
    """Names of the obstacles that the swept outline ``path`` comes within ``gap_m`` of - except one that
    ``start`` (the moving object's outline now, part of ``path``) is already that close to and that the
    move brings no closer (its overlap with the obstacle grown by ``gap_m`` deepens by at most ``tol_m``).
    An object left next to another by a move (pushes land within a centimetre or so, and a neighbour's
    push can nudge it) may still move away from it or along it; it may not move into it."""
    hits = []
    for name in blockers(path, others, gap_m):
        grown = _inflate(others[name], gap_m)
        before = overlap_depth(start, grown)
        if before > 1e-4 and overlap_depth(path, grown) <= before + tol_m:
            continue
        hits.append(name)
    return hits


def is_free(scene: Scene, outline: np.ndarray, others: Mapping[str, np.ndarray], cfg: PlacementConfig) -> bool:
    return on_table(scene, outline, cfg.table_margin_m) and not blockers(outline, others, cfg.gap_m / 2)


def find_free_spot(scene: Scene, local_outline: np.ndarray, near: Pose2D, others: Mapping[str, np.ndarray],
                   cfg: PlacementConfig, avoid: Iterable[np.ndarray] = (), max_radius_m: float = 1.5,
                   inside: Region | None = None) -> Pose2D | None:
    """The free pose closest to ``near`` (same yaw) for an object with outline ``local_outline`` (object
    frame), on the table, clear of ``others`` and of the outlines in ``avoid``; inside ``inside`` when
    given. Searches a grid of step ``cfg.search_step_m``; None when nothing is free."""
    obstacles = dict(others)
    obstacles.update({f"__avoid{i}": a for i, a in enumerate(avoid)})
    for dx, dy in _offsets(cfg.search_step_m, max_radius_m):
        pose = Pose2D(near.x + dx, near.y + dy, near.yaw)
        outline = pose.transform_points(local_outline)
        if inside is not None and not all(inside.contains(p) for p in outline):
            continue
        if is_free(scene, outline, obstacles, cfg):
            return pose
    return None


@lru_cache(maxsize=32)
def _offsets(step: float, max_radius_m: float) -> tuple[tuple[float, float], ...]:
    """Grid offsets (m) within ``max_radius_m``, nearest first (ties in a fixed order)."""
    n = int(max_radius_m / step)
    offsets = [(i * step, j * step) for i in range(-n, n + 1) for j in range(-n, n + 1)
               if math.hypot(i, j) * step <= max_radius_m]
    offsets.sort(key=lambda o: (round(math.hypot(*o), 9), o))
    return tuple(offsets)


def region_slot(scene: Scene, region: Region, local_outline: np.ndarray, yaw: float,
                others: Mapping[str, np.ndarray], cfg: PlacementConfig) -> Pose2D | None:
    """A free pose for the object inside ``region``: its centre if free, else the free spot nearest the
    centre whose whole outline lies in the region; if nothing fits inside, the free spot nearest the centre
    whose centre lies in the region. None when the region is full."""
    centre = Pose2D(region.center[0], region.center[1], yaw)
    spot = find_free_spot(scene, local_outline, centre, others, cfg, max_radius_m=max(region.size), inside=region)
    if spot is not None:
        return spot
    spot = find_free_spot(scene, local_outline, centre, others, cfg, max_radius_m=max(region.size))
    if spot is not None and region.contains(spot.xy):
        return spot
    return None


def target_key(name: str) -> str:
    """The key under which the target outline of object ``name`` is reserved among obstacles."""
    return f"target of {name}"

"""Detours on a crowded table: a grid search for a path of straight pushes around the other objects.

The object keeps its start yaw while it travels (the last segment turns it to the target yaw). A* runs on
a grid of ``step_m`` (8-connected) over the positions where the object's outline is on the table and
clear of every other object (grown by ``clearance_m``); the search ends at the first cell from which the
straight corridor to the target is clear. The cell path is then shortened greedily to as few straight
segments as the corridor checks allow. :func:`route` returns the via points (without the start, with the
target last) or None.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Mapping

import numpy as np

from hardware.geometry import Pose2D
from hardware.scene import Scene

from .placement import blockers, on_table, path_blockers

__all__ = ["route"]


def route(scene: Scene, name: str, start: Pose2D, target: Pose2D, others: Mapping[str, np.ndarray],
          corridor_fn, clearance_m: float = 0.01, table_margin_m: float = 0.01, step_m: float = 0.03,
          max_expansions: int = 4000, via_clearance_m: float | None = None) -> list[Pose2D] | None:
    """Via points from ``start`` to ``target`` for ``name`` past ``others`` (outlines, table frame, m).

    ``corridor_fn(name, a, b)`` gives the swept outline of a straight move (the planner's ``corridor``).
    The grid's cells (so every via point) keep ``via_clearance_m`` (default ``clearance_m``) from the others,
    so the hand has room beside and behind the object on the way; every leg's corridor is checked clear, and
    a path whose legs cannot all be cleared is None."""
    via_gap = clearance_m if via_clearance_m is None else via_clearance_m
    local = scene.object(name).local_footprint()

    def clear(a: Pose2D, b: Pose2D) -> bool:
        return not path_blockers(corridor_fn(name, a, b), a.transform_points(local), others, clearance_m)

    free_cache: dict[tuple[int, int], bool] = {}

    def pose(cell: tuple[int, int]) -> Pose2D:
        return Pose2D(start.x + cell[0] * step_m, start.y + cell[1] * step_m, start.yaw)

    def free(cell: tuple[int, int]) -> bool:
        if cell not in free_cache:
            outline = pose(cell).transform_points(local)
            free_cache[cell] = on_table(scene, outline, table_margin_m) and not blockers(outline, others, via_gap)
        return free_cache[cell]

    def h(cell: tuple[int, int]) -> float:
        p = pose(cell)
        return math.hypot(p.x - target.x, p.y - target.y)

    start_cell = (0, 0)
    came: dict[tuple[int, int], tuple[int, int] | None] = {start_cell: None}
    cost = {start_cell: 0.0}
    heap = [(h(start_cell), 0.0, start_cell)]
    end = None
    expansions = 0
    while heap and expansions < max_expansions:
        _, g, cell = heapq.heappop(heap)
        if g > cost[cell] + 1e-12:
            continue
        expansions += 1
        if cell != start_cell and clear(pose(cell), target):
            end = cell
            break
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                if di == dj == 0:
                    continue
                nxt = (cell[0] + di, cell[1] + dj)
                ng = g + step_m * math.hypot(di, dj)
                if ng < cost.get(nxt, math.inf) and free(nxt) and (cell != start_cell or clear(start, pose(nxt))):
                    cost[nxt], came[nxt] = ng, cell
                    heapq.heappush(heap, (ng + h(nxt), ng, nxt))
    if end is None:
        return None
    cells = []
    c: tuple[int, int] | None = end
    while c is not None:
        cells.append(c)
        c = came[c]
    path = [start] + [pose(c) for c in reversed(cells[:-1])] + [target]
    via: list[Pose2D] = []
    i = 0
    while i < len(path) - 1:
        j = next((k for k in range(len(path) - 1, i, -1) if clear(path[i], path[k])), None)
        if j is None:
            return None
        via.append(path[j])
        i = j
    return via

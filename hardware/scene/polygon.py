"""Convex-polygon helpers for footprints on the table plane (all coordinates in metres).

Footprints are ``(K, 2)`` arrays of vertices in counter-clockwise order, no repeated closing vertex.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "convex_hull_2d",
    "rectangle",
    "circle_polygon",
    "overlap_depth",
    "polygon_distance",
    "polygon_area",
    "point_segment_distance",
    "near_polyline",
]

#: Number of vertices used to approximate a circle (vertices lie on the circle).
CIRCLE_SEGMENTS = 48


def convex_hull_2d(points: np.ndarray) -> np.ndarray:
    """Convex hull (K, 2), counter-clockwise, of points (N, 2) (Andrew's monotone chain).

    Collinear points are dropped. Fewer than 3 distinct points are returned as they are.
    """
    pts = np.unique(np.asarray(points, dtype=float).reshape(-1, 2), axis=0)  # sorted by x, then y
    if len(pts) < 3:
        return pts

    def cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
        return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))

    lower: list[np.ndarray] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 1e-15:
            lower.pop()
        lower.append(p)
    upper: list[np.ndarray] = []
    for p in pts[::-1]:
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 1e-15:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def rectangle(center: tuple[float, float], size: tuple[float, float], yaw: float = 0.0) -> np.ndarray:
    """Rectangle (4, 2) CCW with full extents ``size`` (m), rotated by ``yaw`` (rad) about its centre."""
    hx, hy = size[0] / 2.0, size[1] / 2.0
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    c, s = np.cos(yaw), np.sin(yaw)
    return local @ np.array([[c, -s], [s, c]]).T + np.asarray(center, dtype=float)


def circle_polygon(center: tuple[float, float], radius: float, n: int = CIRCLE_SEGMENTS) -> np.ndarray:
    """Regular n-gon (n, 2) CCW with its vertices on the circle of ``radius`` (m)."""
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.stack([np.cos(t), np.sin(t)], axis=1) * radius + np.asarray(center, dtype=float)


def _edge_normals(poly: np.ndarray) -> np.ndarray:
    edges = np.roll(poly, -1, axis=0) - poly
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
    lengths = np.linalg.norm(normals, axis=1)
    return normals[lengths > 1e-12] / lengths[lengths > 1e-12, None]


def overlap_depth(a: np.ndarray, b: np.ndarray) -> float:
    """Separating-axis test for convex polygons ``a`` (N, 2) and ``b`` (M, 2).

    Returns the smallest overlap (m) of the two projections over all edge normals: > 0 means the
    polygons interpenetrate by at least that much along every axis; <= 0 means they are separated
    (or touching, for 0).
    """
    axes = np.concatenate([_edge_normals(a), _edge_normals(b)])
    pa, pb = a @ axes.T, b @ axes.T  # (N, A), (M, A)
    overlap = np.minimum(pa.max(0), pb.max(0)) - np.maximum(pa.min(0), pb.min(0))
    return float(overlap.min())


def point_segment_distance(p: np.ndarray, s0: np.ndarray, s1: np.ndarray) -> np.ndarray:
    """Distances (N, M) from points p (N, 2) to segments s0->s1 (M, 2)."""
    d = s1 - s0
    denom = np.maximum((d * d).sum(1), 1e-30)
    t = np.clip(((p[:, None, :] - s0[None]) * d[None]).sum(-1) / denom, 0.0, 1.0)
    closest = s0[None] + t[..., None] * d[None]
    return np.linalg.norm(p[:, None, :] - closest, axis=-1)


def near_polyline(points: np.ndarray, vertices: np.ndarray, reach_m: float) -> np.ndarray:
    """(N,) bool: which of ``points`` (N, 2) lie within ``reach_m`` (m) of the polyline ``vertices`` (K, 2)."""
    d = point_segment_distance(np.asarray(points, float), vertices[:-1], vertices[1:])
    return d.min(axis=1) <= reach_m


def polygon_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Smallest distance (m) between convex polygons ``a`` and ``b``; 0 if they touch or overlap."""
    if overlap_depth(a, b) >= 0.0:
        return 0.0
    da = point_segment_distance(a, b, np.roll(b, -1, axis=0)).min()
    db = point_segment_distance(b, a, np.roll(a, -1, axis=0)).min()
    return float(min(da, db))


def polygon_area(poly: np.ndarray) -> float:
    """Signed area (m^2) by the shoelace formula; positive for counter-clockwise polygons."""
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))

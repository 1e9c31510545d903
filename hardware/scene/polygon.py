"""Convex-polygon helpers for footprints on the table plane (all coordinates in metres).

Footprints are ``(K, 2)`` arrays of vertices in counter-clockwise order, no repeated closing vertex.
"""

from __future__ import annotations

import math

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
    "edge_lines",
    "ray_exit_distance",
    "clamp_to_face",
    "pick_face",
    "polygon_centroid",
    "footprint_contacts",
    "outside_distance",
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
    edges = np.empty_like(poly, dtype=float)
    edges[:-1] = poly[1:] - poly[:-1]
    edges[-1] = poly[0] - poly[-1]
    normals = edges[:, ::-1] * np.array([1.0, -1.0])  # (dy, -dx)
    lengths = np.sqrt(np.einsum("ij,ij->i", normals, normals))
    keep = lengths > 1e-12
    return normals[keep] / lengths[keep, None]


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


def edge_lines(poly: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Outward unit normals (K, 2) and offsets (K,) of the edges of a CCW convex polygon (K, 2), edge ``i``
    from vertex ``i`` to ``i + 1``: inside is ``n . x <= b`` for every edge."""
    e = np.roll(poly, -1, axis=0) - poly
    n = np.stack([e[:, 1], -e[:, 0]], axis=1)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return n, np.einsum("ij,ij->i", n, poly)


def ray_exit_distance(poly: np.ndarray, origin: np.ndarray, direction: np.ndarray) -> float:
    """Distance (m) from ``origin`` (inside the CCW convex polygon (K, 2)) along the unit ``direction`` (2,)
    to the polygon's boundary."""
    n, b = edge_lines(poly)
    nd = n @ direction
    ok = nd > 1e-12
    return float(np.min((b[ok] - n[ok] @ origin) / nd[ok]))


def clamp_to_face(poly: np.ndarray, origin: np.ndarray, u: np.ndarray, max_off_rad: float) -> np.ndarray:
    """Push direction (2,) within ``max_off_rad`` of the inward normal of the face that the ray from ``origin``
    along ``-u`` leaves the CCW convex polygon (K, 2) through. Pushing a face far off its normal slides the
    fingertip along it and the object moves along the normal instead, turning; inside this cone (about the
    fingertip's friction cone) the object goes where it is pushed."""
    n, b = edge_lines(poly)
    nd = n @ (-u)
    ok = np.flatnonzero(nd > 1e-12)
    face = ok[int(np.argmin((b[ok] - n[ok] @ origin) / nd[ok]))]
    inward = -n[face]
    off = math.atan2(inward[0] * u[1] - inward[1] * u[0], float(inward @ u))
    if abs(off) <= max_off_rad:
        return u
    a = math.copysign(max_off_rad, off)
    return np.array([inward[0] * math.cos(a) - inward[1] * math.sin(a), inward[0] * math.sin(a) + inward[1] * math.cos(a)])


def pick_face(poly: np.ndarray, u: np.ndarray, min_face_m: float, max_turn_rad: float = math.pi / 4) -> int | None:
    """The edge of a CCW convex polygon (K, 2) at least ``min_face_m`` long whose inward normal is closest to
    the push direction ``u`` (2,), unit: index ``i`` for the edge ``poly[i] -> poly[i + 1]``; None when no
    edge is that long (round outlines) or when the closest one's inward normal is more than ``max_turn_rad``
    from ``u`` (an outline with one long face and a curve elsewhere, pushed from the curve's side; a box
    always has a face within 45 deg)."""
    n, _ = edge_lines(poly)
    lengths = np.linalg.norm(np.roll(poly, -1, axis=0) - poly, axis=1)
    ok = np.flatnonzero(lengths >= min_face_m)
    if len(ok) == 0:
        return None
    best = int(ok[int(np.argmax(-n[ok] @ u))])
    return best if float(-n[best] @ u) >= math.cos(max_turn_rad) - 1e-9 else None


def polygon_centroid(poly: np.ndarray) -> np.ndarray:
    """Area centroid (2,) of a CCW polygon (K, 2): the centre of friction under uniform pressure."""
    x, y = poly[:, 0], poly[:, 1]
    x1, y1 = np.roll(x, -1), np.roll(y, -1)
    cross = x * y1 - x1 * y
    area = cross.sum() / 2.0
    if abs(area) < 1e-12:
        return poly.mean(axis=0)
    return np.array([((x + x1) * cross).sum(), ((y + y1) * cross).sum()]) / (6.0 * area)


def footprint_contacts(poly: np.ndarray, spacing_m: float = 0.01, smooth_m: float = 0.015, face_m: float = 0.02,
                       corner_m: float = 0.006) -> tuple[np.ndarray, np.ndarray]:
    """Candidate contacts on a CCW convex outline (K, 2), object frame: points (M, 2) and their outward
    normals (M, 2).

    On a *face* (an edge at least ``face_m`` long) the points run from ``corner_m`` after its first corner
    to ``corner_m`` before its last, at most ``spacing_m`` apart, with the face's own normal: the points
    near the corners are the ones with the longest lever for turning the object. Elsewhere (a finely
    tessellated curve: a mesh, a cylinder) points every ``spacing_m`` along the boundary get normals
    averaged over ``smooth_m`` of boundary, and those where that normal is more than 20 deg off their
    edge's (a sharp corner, where it is ill defined) are dropped."""
    n, _ = edge_lines(poly)
    seg = np.roll(poly, -1, axis=0) - poly
    lengths = np.linalg.norm(seg, axis=1)
    face = lengths >= max(face_m, 2.0 * corner_m)
    face_pts, face_normals = [], []
    for i in np.flatnonzero(face):
        count = int(math.ceil((lengths[i] - 2.0 * corner_m) / spacing_m)) + 1
        t = np.linspace(corner_m, lengths[i] - corner_m, count) / lengths[i]
        face_pts.append(poly[i] + seg[i] * t[:, None])
        face_normals.append(np.repeat(n[i][None, :], count, axis=0))
    cum = np.concatenate([[0.0], np.cumsum(lengths)])
    perimeter = cum[-1]
    s = np.arange(0.5 * spacing_m, perimeter, spacing_m)
    edge = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(poly) - 1)
    s, edge = s[~face[edge]], edge[~face[edge]]
    pts = poly[edge] + seg[edge] * ((s - cum[edge]) / lengths[edge])[:, None]
    # smoothed normal: length-weighted average of the edge normals within +-smooth_m along the boundary
    mids = cum[:-1] + lengths / 2.0
    d = np.abs(s[:, None] - mids[None, :])
    d = np.minimum(d, perimeter - d)
    w = lengths[None, :] * (d <= smooth_m + lengths[None, :] / 2.0)
    normals = w @ n
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    keep = np.einsum("ij,ij->i", normals, n[edge]) >= math.cos(math.radians(20))
    return (np.concatenate([*face_pts, pts[keep]]).reshape(-1, 2),
            np.concatenate([*face_normals, normals[keep]]).reshape(-1, 2))


def outside_distance(poly: np.ndarray, p: np.ndarray) -> float:
    """Distance (m) from ``p`` (2,) to a CCW convex polygon (K, 2) (0 inside; an upper bound off the edges)."""
    n, b = edge_lines(poly)
    return max(0.0, float(np.max(n @ p - b)))

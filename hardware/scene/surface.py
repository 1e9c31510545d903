"""Object surface geometry: nearest surface points (d of Sec. 3.1.1, eq. 4) and surface point clouds (D).

An object is a union of convex solids in its own frame (the scene object frame of
:mod:`hardware.scene.schema`): boxes (box, compound parts), an upright cylinder, or convex meshes (the
collision pieces MuJoCo uses). For a point outside the object the nearest surface point is the nearest
point over the solids; for the cap centres of fingertips (which stay r away from the surface, or less
than r inside it when pressing) that is exact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hardware.scene.schema import BoxObject, CompoundObject, CylinderObject, MeshObject, ObjectBase


@dataclass(frozen=True)
class _Box:
    center: np.ndarray  # (3,) m
    yaw: float  # rad about z
    half: np.ndarray  # (3,) m

    def rot(self) -> np.ndarray:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def closest(self, p: np.ndarray) -> np.ndarray:
        R = self.rot()
        local = (p - self.center) @ R
        return np.clip(local, -self.half, self.half) @ R.T + self.center

    def area_faces(self) -> list[tuple[float, np.ndarray, int]]:
        h = self.half
        return [(4 * h[(a + 1) % 3] * h[(a + 2) % 3], np.eye(3)[a] * sgn, a) for a in range(3) for sgn in (-1, 1)]

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        faces = self.area_faces()
        areas = np.array([f[0] for f in faces])
        idx = rng.choice(len(faces), size=n, p=areas / areas.sum())
        pts = rng.uniform(-1, 1, size=(n, 3)) * self.half
        for k, (_, normal, axis) in enumerate(faces):
            sel = idx == k
            pts[sel, axis] = normal[axis] * self.half[axis]
        return pts @ self.rot().T + self.center

    def contains(self, p: np.ndarray, eps: float) -> np.ndarray:
        local = (p - self.center) @ self.rot()
        return np.all(np.abs(local) < self.half - eps, axis=-1)


@dataclass(frozen=True)
class _Cylinder:
    radius: float
    half_height: float

    def closest(self, p: np.ndarray) -> np.ndarray:
        xy = p[..., :2]
        r = np.linalg.norm(xy, axis=-1, keepdims=True)
        scale = np.where(r > self.radius, self.radius / np.maximum(r, 1e-12), 1.0)
        out = np.concatenate([xy * scale, np.clip(p[..., 2:3], -self.half_height, self.half_height)], axis=-1)
        return out

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        side = 2 * math.pi * self.radius * 2 * self.half_height
        cap = math.pi * self.radius ** 2
        idx = rng.choice(3, size=n, p=np.array([side, cap, cap]) / (side + 2 * cap))
        th = rng.uniform(0, 2 * math.pi, n)
        rr = np.where(idx == 0, self.radius, self.radius * np.sqrt(rng.uniform(0, 1, n)))
        z = np.where(idx == 0, rng.uniform(-self.half_height, self.half_height, n),
                     np.where(idx == 1, -self.half_height, self.half_height))
        return np.stack([rr * np.cos(th), rr * np.sin(th), z], axis=1)

    def contains(self, p: np.ndarray, eps: float) -> np.ndarray:
        return (np.linalg.norm(p[..., :2], axis=-1) < self.radius - eps) & (np.abs(p[..., 2]) < self.half_height - eps)


class _Convex:
    """A convex polyhedron given by its hull's face planes ``n . x <= b``.

    The nearest surface point of an outside point is its projection on the most violated face plane
    when that projection lies on the hull (exact); otherwise (edge and vertex regions) the nearest of
    a dense set of surface samples and the vertices (within about a millimetre for hand-sized pieces)."""

    SAMPLES = 4000

    def __init__(self, vertices: np.ndarray, faces: np.ndarray):
        import trimesh  # lazy: trimesh loads only for meshes

        self.mesh = trimesh.Trimesh(np.asarray(vertices, float), np.asarray(faces, int), process=True).convex_hull
        self.normals = np.asarray(self.mesh.face_normals, float)
        self.offsets = np.einsum("ij,ij->i", self.normals, np.asarray(self.mesh.triangles_center))
        from scipy.spatial import cKDTree  # lazy: scipy loads only where it is used

        pts, _ = trimesh.sample.sample_surface(self.mesh, self.SAMPLES, seed=0)
        self.samples = np.concatenate([np.asarray(pts), np.asarray(self.mesh.vertices)])
        self._tree = cKDTree(self.samples)

    def _signed(self, p: np.ndarray) -> np.ndarray:
        return p @ self.normals.T - self.offsets  # (N, F)

    def closest(self, p: np.ndarray) -> np.ndarray:
        flat = np.atleast_2d(p).reshape(-1, 3)
        sd = self._signed(flat)
        k = np.argmax(sd, axis=1)
        worst = sd[np.arange(len(flat)), k]
        proj = flat - worst[:, None] * self.normals[k]
        on_hull = np.all(self._signed(proj) <= 1e-6, axis=1)
        out = np.where((worst <= 0)[:, None], flat, proj)
        bad = (worst > 0) & ~on_hull
        if bad.any():
            out[bad] = self.samples[self._tree.query(flat[bad])[1]]
        return out.reshape(np.shape(p))

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        import trimesh  # lazy: trimesh loads only for meshes

        pts, _ = trimesh.sample.sample_surface(self.mesh, n, seed=int(rng.integers(2**31)))
        return np.asarray(pts)

    def contains(self, p: np.ndarray, eps: float) -> np.ndarray:
        return np.all(self._signed(np.atleast_2d(p)) < -eps, axis=1)

    @property
    def area(self) -> float:
        return float(self.mesh.area)


def _area(part) -> float:
    if isinstance(part, _Box):
        return float(sum(f[0] for f in part.area_faces()))
    if isinstance(part, _Cylinder):
        return 2 * math.pi * part.radius * (2 * part.half_height + part.radius)
    return part.area


class ObjectGeometry:
    """Surface queries of one scene object in its own frame (m). Build with :meth:`of`."""

    def __init__(self, parts: list, bottom_z_m: float, height_m: float):
        self.parts = parts
        self.bottom_z_m = bottom_z_m
        """z of the object's base in its frame (m): the object rests on the table there."""
        self.height_m = height_m

    @classmethod
    def of(cls, obj: ObjectBase) -> ObjectGeometry:
        lo, hi = obj.local_bounds()
        if isinstance(obj, BoxObject):
            parts = [_Box(np.zeros(3), 0.0, np.asarray(obj.size) / 2)]
        elif isinstance(obj, CylinderObject):
            parts = [_Cylinder(obj.radius, obj.height / 2)]
        elif isinstance(obj, CompoundObject):
            parts = [_Box(np.asarray(p.pos, float), p.yaw_rad, np.asarray(p.size) / 2) for p in obj.parts]
        elif isinstance(obj, MeshObject):
            parts = [_Convex(v, f) for v, f in obj.convex_pieces()]
        else:  # pragma: no cover - the schema has no other shapes
            raise ValueError(f"object {obj.name!r}: unsupported shape {type(obj).__name__}")
        return cls(parts, float(lo[2]), float(hi[2] - lo[2]))

    def closest(self, points: np.ndarray) -> np.ndarray:
        """Nearest surface points (N, 3) to points (N, 3) outside the object, object frame (m)."""
        p = np.atleast_2d(np.asarray(points, float))
        best = None
        best_d = None
        for part in self.parts:
            q = part.closest(p)
            d = np.linalg.norm(p - q, axis=1)
            if best is None:
                best, best_d = q, d
            else:
                sel = d < best_d
                best[sel], best_d[sel] = q[sel], d[sel]
        return best

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Distance (N,) m from points outside the object to its surface (0 inside)."""
        p = np.atleast_2d(np.asarray(points, float))
        return np.linalg.norm(p - self.closest(p), axis=1)

    def sample_surface(self, rng: np.random.Generator, n: int, skip_bottom: bool = True) -> np.ndarray:
        """``n`` points (n, 3) spread over the outer surface by area, object frame (m).

        Points inside another part of a compound are dropped, and with ``skip_bottom`` so are those on
        the face resting on the table (the depth cameras cannot see it)."""
        areas = np.array([_area(p) for p in self.parts])
        out: list[np.ndarray] = []
        have = 0
        for _ in range(8):
            counts = rng.multinomial(2 * n, areas / areas.sum())
            for k, (part, c) in enumerate(zip(self.parts, counts, strict=True)):
                if c == 0:
                    continue
                pts = part.sample(rng, int(c))
                keep = np.ones(len(pts), bool)
                for j, other in enumerate(self.parts):
                    if j != k:
                        keep &= ~other.contains(pts, 1e-4)
                if skip_bottom:
                    keep &= pts[:, 2] > self.bottom_z_m + 1e-4
                out.append(pts[keep])
                have += int(keep.sum())
            if have >= n:
                break
        pts = np.concatenate(out)
        return pts[rng.permutation(len(pts))[:n]] if len(pts) >= n else pts[rng.integers(len(pts), size=n)]

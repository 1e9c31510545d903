"""Sight geometry shared by the simulated object trackers (:mod:`hardware.sim.tracker_model`,
:mod:`hardware.sim.markerless_model`): whether a camera's ray to a point arrives unobstructed
(``mj_multiRay`` over every visible geom, so the hand, the arm, other objects and the table hide points
exactly where the rendered views show them), the world's cameras as projective views, and the rotation
errors both trackers draw."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from ..errors import ConfigError

if TYPE_CHECKING:
    from .world import SimWorld

__all__ = ["LIFT_M", "RAY_TOLERANCE_M", "SightView", "perturbed", "quats_to_mats", "require_cameras",
           "unobstructed", "world_views"]

LIFT_M = 0.002
"""Test points sit this far off the surface along its normal, so the object's own face does not hide them."""
RAY_TOLERANCE_M = 0.001
"""A ray that meets a geom less than this short of its point still counts as arriving."""


def unobstructed(world: SimWorld, origin: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(N,) bool: whether the ray from ``origin`` (3,) to each of ``points`` (N, 3) (table frame, m) arrives
    without meeting a visible geom first."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    n = len(points)
    if n == 0:
        return np.zeros(0, dtype=bool)
    vec = points - origin
    dist = np.linalg.norm(vec, axis=1)
    dirs = vec / np.maximum(dist, 1e-12)[:, None]
    geom = np.empty(n, dtype=np.int32)
    hit = np.empty(n, dtype=float)
    mujoco.mj_multiRay(world.model, world.data, np.asarray(origin, dtype=float), dirs.ravel(), None, 1, -1, geom,
                       hit, None, n, float(dist.max()) + 0.01)
    return (hit < 0) | (hit >= dist - RAY_TOLERANCE_M)


@dataclass(frozen=True)
class SightView:
    """A world camera for projection: T_table_camera rotation (3, 3) and position (3,), intrinsics."""

    name: str
    R: np.ndarray
    t: np.ndarray
    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    def project(self, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixels (N, 2) of table-frame points (N, 3) and their depths (N,) along the optical axis."""
        p = (pts - self.t) @ self.R
        z = p[:, 2]
        zs = np.where(z > 1e-6, z, 1e-6)
        return np.column_stack([self.fx * p[:, 0] / zs + self.cx, self.fy * p[:, 1] / zs + self.cy]), z

    def inside(self, uv: np.ndarray, z: np.ndarray) -> np.ndarray:
        """(N,) bool: in front of the camera and inside the image."""
        return (z > 1e-6) & (uv[:, 0] >= 0) & (uv[:, 0] <= self.width - 1) & (uv[:, 1] >= 0) & \
            (uv[:, 1] <= self.height - 1)

    def rays(self, uv: np.ndarray) -> np.ndarray:
        """Table-frame directions (N, 3) of the rays through pixels ``uv`` (N, 2)."""
        d = np.column_stack([(uv[:, 0] - self.cx) / self.fx, (uv[:, 1] - self.cy) / self.fy, np.ones(len(uv))])
        return d @ self.R.T


def quats_to_mats(q: np.ndarray) -> np.ndarray:
    """Unit quaternions (N, 4) (w, x, y, z) -> rotation matrices (N, 3, 3)."""
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
                     2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
                     2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], axis=1).reshape(-1, 3, 3)


def world_views(world: SimWorld) -> list[SightView]:
    """The world's cameras as they are now (their poses from the simulation state)."""
    out = []
    for name in world.camera_names:
        k, (R, t) = world.camera_intrinsics(name), world.camera_frame(name)
        out.append(SightView(name, R, t, k.fx, k.fy, k.cx, k.cy, k.width, k.height))
    return out


def require_cameras(world: SimWorld, model: str) -> None:
    if not world.camera_names:
        raise ConfigError(f"the {model} tracker model needs the world's cameras; this world has none (use the "
                          f"'exact' tracker model)")


def perturbed(R: np.ndarray, yaw_err: np.ndarray, tilt_err: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Rotations (N, 3, 3) ``R`` turned by ``yaw_err`` (N,) rad about the vertical and tipped by ``tilt_err``
    (N,) rad about random horizontal axes (Rodrigues' formula)."""
    a = rng.uniform(0.0, 2.0 * math.pi, len(R))
    kx, ky = np.cos(a), np.sin(a)
    K = np.zeros((len(R), 3, 3))
    K[:, 0, 2], K[:, 1, 2], K[:, 2, 0], K[:, 2, 1] = ky, -kx, -ky, kx
    s, c = np.sin(tilt_err)[:, None, None], np.cos(tilt_err)[:, None, None]
    tip = np.eye(3) + s * K + (1.0 - c) * (K @ K)
    cz, sz = np.cos(yaw_err), np.sin(yaw_err)
    Rz = np.zeros((len(R), 3, 3))
    Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1], Rz[:, 2, 2] = cz, -sz, sz, cz, 1.0
    return Rz @ tip @ R

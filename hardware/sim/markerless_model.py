"""The simulated markerless tracker (e.g. a model-based pose tracker on the depth cameras, the paper's
FoundationPose): points sampled over the object's outline and top are tested for visibility from the
world's cameras (:func:`hardware.sim.sight.unobstructed`); the object is tracked while at least
``min_visible_fraction`` of the points facing some camera are visible there, with white pose noise
shrinking as 1/sqrt(cameras that see it).

Sources and figures: docs/hardware.md, "Simulated object tracking".
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ConfigError
from ..geometry import Pose3D
from .sight import LIFT_M, perturbed, require_cameras, unobstructed, world_views

if TYPE_CHECKING:
    from ..scene.schema import ObjectBase
    from .world import SimWorld

__all__ = ["MarkerlessModel", "MarkerlessModelConfig"]


@dataclass(frozen=True)
class MarkerlessModelConfig:
    """Visibility threshold and pose errors of the simulated markerless tracker (m, rad)."""

    min_visible_fraction: float = 0.4
    """Share of the sample points facing a camera that must be visible to it for a pose."""
    min_facing_points: int = 4
    """A camera facing fewer sample points than this gives no pose."""
    position_noise_m: float = 0.003
    """RMS position error per axis on the table, with one camera."""
    yaw_noise_rad: float = math.radians(1.5)
    tilt_noise_rad: float = math.radians(1.0)
    outline_points: int = 8
    """Points around the outline, at two heights; the top adds its centre and a ring of the same count."""

    def __post_init__(self) -> None:
        if not 0 < self.min_visible_fraction <= 1:
            raise ConfigError(f"MarkerlessModelConfig.min_visible_fraction must be in (0, 1], got "
                              f"{self.min_visible_fraction}")
        if self.min_facing_points < 1 or self.outline_points < 3:
            raise ConfigError("MarkerlessModelConfig: min_facing_points must be >= 1 and outline_points >= 3, got "
                              f"{self.min_facing_points} and {self.outline_points}")
        for name in ("position_noise_m", "yaw_noise_rad", "tilt_noise_rad"):
            if getattr(self, name) < 0:
                raise ConfigError(f"MarkerlessModelConfig.{name} must be >= 0, got {getattr(self, name)}")


def _sample_points(obj: ObjectBase, count: int) -> tuple[np.ndarray, np.ndarray]:
    """Points (N, 3) on the outline at 1/4 and 3/4 of the height and on the top (its centre and a ring
    halfway in), with unit normals (N, 3), object frame."""
    lo, hi = obj.local_bounds()
    outline = np.asarray(obj.local_footprint(), dtype=float)
    per = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(np.vstack([outline, outline[:1]]), axis=0), axis=1))])
    s = np.linspace(0.0, per[-1], count, endpoint=False)
    ring = np.column_stack([np.interp(s, per, np.append(outline[:, i], outline[0, i])) for i in (0, 1)])
    centre = outline.mean(axis=0)
    radial = ring - centre
    radial /= np.maximum(np.linalg.norm(radial, axis=1), 1e-9)[:, None]
    pts, nrm = [], []
    for f in (0.25, 0.75):
        z = lo[2] + f * (hi[2] - lo[2])
        pts.append(np.column_stack([ring, np.full(count, z)]))
        nrm.append(np.column_stack([radial, np.zeros(count)]))
    top = np.vstack([centre, centre + 0.5 * (ring - centre)])
    pts.append(np.column_stack([top, np.full(len(top), hi[2])]))
    nrm.append(np.tile([0.0, 0.0, 1.0], (len(top), 1)))
    return np.vstack(pts), np.vstack(nrm)


class MarkerlessModel:
    """A markerless tracker of every object of ``world`` from its cameras (see the module docstring)."""

    def __init__(self, world: SimWorld, config: MarkerlessModelConfig, rng: np.random.Generator):
        require_cameras(world, "markerless")
        self.world, self.config, self.rng = world, config, rng
        self.samples = {n: _sample_points(world.scene.object(n), config.outline_points) for n in world.object_names}

    def measure(self, poses: dict[str, Pose3D]) -> dict[str, Pose3D | None]:
        """The tracked pose of every object in ``poses`` (their true poses), None where too little is visible."""
        cfg, rng = self.config, self.rng
        names = list(poses)
        owner = np.concatenate([np.full(len(self.samples[n][0]), k) for k, n in enumerate(names)])
        R = [poses[n].rotation for n in names]
        pts = np.vstack([poses[n].position + self.samples[n][0] @ R[k].T for k, n in enumerate(names)])
        nrm = np.vstack([self.samples[n][1] @ R[k].T for k, n in enumerate(names)])
        seen_by = np.zeros(len(names), dtype=int)
        for view in world_views(self.world):
            to_cam = view.t - pts
            uv, z = view.project(pts)
            facing = (np.einsum("ij,ij->i", nrm, to_cam) > 0.1 * np.linalg.norm(to_cam, axis=1)) & view.inside(uv, z)
            idx = np.flatnonzero(facing)
            ok = unobstructed(self.world, view.t, pts[idx] + LIFT_M * nrm[idx])
            n_facing = np.bincount(owner[idx], minlength=len(names))
            n_ok = np.bincount(owner[idx], weights=ok, minlength=len(names))
            seen_by += (n_facing >= cfg.min_facing_points) & (n_ok >= cfg.min_visible_fraction * np.maximum(n_facing, 1))
        out: dict[str, Pose3D | None] = {}
        for k, name in enumerate(names):
            if seen_by[k] == 0:
                out[name] = None
                continue
            scale = 1.0 / math.sqrt(int(seen_by[k]))
            pose = poses[name]
            p = pose.position.copy()
            p[:2] += rng.normal(0.0, cfg.position_noise_m * scale, 2)
            R_est = perturbed(R[k][None], rng.normal(0.0, cfg.yaw_noise_rad * scale, 1),
                               rng.normal(0.0, cfg.tilt_noise_rad * scale, 1), rng)[0]
            out[name] = Pose3D.from_rotation(R_est, p)
        return out

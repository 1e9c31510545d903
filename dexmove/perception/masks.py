"""Per-view object masks: which pixels of each depth camera show the target object.

:class:`MaskProvider` is the interface; two implementations:

* :class:`SegmentationMasks` (simulation): the renderer's segmentation (``DepthFrame.segmentation``
  with ``labels``), exact up to the pixel grid.
* :class:`DepthClusterMasks` (hardware default): the view's points above the table plane within a radius
  of the tracked object position, clustered (DBSCAN, open3d); the cluster nearest to the tracked position
  is the object. No learned segmenter (the paper uses SAM2); it separates objects that stand apart by
  more than ``cluster_eps_m``.

Masks are ``(H, W)`` bool arrays, one per view name; a view that does not show the object gets an
all-False mask (it then abstains in the silhouette filter, as a view whose mask source missed the object).
"""

from __future__ import annotations

import abc
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from hardware.errors import ConfigError, DeviceError
from hardware.geometry import Pose3D
from hardware.types import DepthFrame

__all__ = ["DepthClusterConfig", "DepthClusterMasks", "MaskProvider", "SegmentationMasks"]


class MaskProvider(abc.ABC):
    """Object masks for a set of synchronised views."""

    @abc.abstractmethod
    def masks(self, frames: Mapping[str, DepthFrame], object_name: str,
              object_pose: Pose3D | None = None) -> dict[str, np.ndarray]:
        """``{view: (H, W) bool}`` marking the pixels of ``object_name``. ``object_pose`` (table frame) is
        the tracked pose where the provider needs a prior (hardware); providers may ignore it."""


class SegmentationMasks(MaskProvider):
    """Masks from segmentation rendering (the simulator's cameras fill ``DepthFrame.segmentation``)."""

    def masks(self, frames: Mapping[str, DepthFrame], object_name: str,
              object_pose: Pose3D | None = None) -> dict[str, np.ndarray]:
        out = {}
        for view, f in frames.items():
            if f.segmentation is None:
                raise DeviceError(f"camera {view!r} gives no segmentation; use DepthClusterMasks (the hardware "
                                  "default) for cameras without one")
            ids = [k for k, name in f.labels.items() if name == object_name]
            if not ids:
                raise ConfigError(f"camera {view!r} does not know object {object_name!r}; its labels: "
                                  f"{sorted(f.labels.values())}")
            out[view] = np.isin(f.segmentation, ids)
        return out


@dataclass(frozen=True)
class DepthClusterConfig:
    """Depth-based masks (metres)."""

    min_height_m: float = 0.004
    """Points below this height above the table plane (z = 0) are table."""
    max_height_m: float = 0.4
    radius_m: float = 0.25
    """Only points within this horizontal distance of the tracked object position are considered."""
    cluster_eps_m: float = 0.012
    """DBSCAN neighbourhood: points closer than this belong to the same cluster (raised to 2 sampled pixel
    footprints at the view's typical depth, so that a far view's object does not fall apart)."""
    min_cluster_points: int = 15
    stride: int = 1
    """Pixel stride when clustering (the mask is then filled at full resolution from the cluster's pixels)."""


class DepthClusterMasks(MaskProvider):
    """The hardware default: points above the table near the tracked object, clustered per view."""

    def __init__(self, config: DepthClusterConfig | None = None):
        self.config = config or DepthClusterConfig()

    def masks(self, frames: Mapping[str, DepthFrame], object_name: str,
              object_pose: Pose3D | None = None) -> dict[str, np.ndarray]:
        if object_pose is None:
            raise ConfigError(f"DepthClusterMasks needs the tracked pose of {object_name!r} (object_pose)")
        return {view: self._view_mask(f, np.asarray(object_pose.position, dtype=float)) for view, f in frames.items()}

    def _view_mask(self, f: DepthFrame, centre: np.ndarray) -> np.ndarray:
        import open3d as o3d  # lazy: open3d loads only where a point cloud is fused

        cfg = self.config
        h, w = f.depth_m.shape
        mask = np.zeros((h, w), dtype=bool)
        vv, uu = np.mgrid[0:h, 0:w]
        valid = f.depth_m > 0
        pts = f.deproject(uu[valid], vv[valid], f.depth_m[valid])
        near = ((pts[:, 2] > cfg.min_height_m) & (pts[:, 2] < cfg.max_height_m)
                & (np.hypot(pts[:, 0] - centre[0], pts[:, 1] - centre[1]) < cfg.radius_m))
        if near.sum() < cfg.min_cluster_points:
            return mask
        idx = np.flatnonzero(near)
        sub = idx[:: cfg.stride]
        # neighbouring pixels must link up: eps at least 2 sampled pixel footprints at the typical depth
        z_cam = float(np.median(f.depth_m[valid][idx]))
        eps = max(cfg.cluster_eps_m, 2.0 * cfg.stride * z_cam / f.intrinsics.fx)
        pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts[sub]))
        labels = np.asarray(pcd.cluster_dbscan(eps=eps, min_points=4, print_progress=False))
        good = [k for k in np.unique(labels) if k >= 0 and np.sum(labels == k) >= cfg.min_cluster_points // cfg.stride]
        if not good:
            return mask
        dist = [np.min(np.hypot(*(pts[sub][labels == k][:, :2] - centre[:2]).T)) for k in good]
        chosen = pts[sub][labels == good[int(np.argmin(dist))]]
        # full resolution: every near point within eps of the chosen cluster
        from scipy.spatial import cKDTree

        d, _ = cKDTree(chosen).query(pts[idx], k=1, distance_upper_bound=eps)
        keep = np.isfinite(d)
        flat = np.flatnonzero(valid.ravel())[idx[keep]]
        mask.ravel()[flat] = True
        return mask

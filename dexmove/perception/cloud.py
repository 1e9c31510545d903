"""The object point cloud D from the three depth cameras (paper Appx. A.3.2).

Pipeline (:func:`object_point_cloud`), every point in the table frame (m):

1. **Per-view masks** from a :class:`~.masks.MaskProvider`; each view's masked depth pixels are
   deprojected with its intrinsics and extrinsics (``DepthFrame.deproject``: T_table_camera) and fused.
2. **Shape from silhouette** (:func:`silhouette_filter`): the intersection (logical AND) of the
   multi-view masks applied to the fused cloud - a point is kept only if it projects inside the object's
   mask in every view that sees that pixel region. A view *sees* a point when the point lies in its image
   with valid depth there and is not occluded (the measured depth is not more than ``occlusion_tol_m``
   in front of the point); a view that does not see a point has no veto, and a point needs the support
   of ``min_support_views`` masks (an occluded view cannot vouch for it either). Masks may be dilated by
   ``mask_dilate_px`` to forgive their edges. This removes what one view's mask let through - table
   pixels at the object's border, a neighbour touching it in that view, flying pixels at depth edges.
3. **Voxel down-sampling** (open3d, ``voxel_size_m``) and **statistical outlier removal**
   (``outlier_neighbors``, ``outlier_std_ratio``).
4. **Fixed-N sampling** to ``num_points`` (``POINT_CLOUD_SIZE`` = 1024, the dataset's ``point_cloud``):
   farthest-point sampling from a seeded first point, or a seeded random choice; with fewer points than
   N, points are repeated (seeded) so the shape is always (N, 3).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

import cv2
import numpy as np

from hardware.errors import ConfigError, DeviceError
from hardware.interfaces import DepthCamera
from hardware.rig import Rig
from hardware.types import DepthFrame

from ..data.schema import POINT_CLOUD_SIZE
from .masks import DepthClusterMasks, MaskProvider, SegmentationMasks

__all__ = ["ObjectCloud", "ObjectCloudConfig", "capture_views", "farthest_point_sampling", "object_point_cloud",
           "perceive_object", "sample_fixed", "silhouette_filter"]


@dataclass(frozen=True)
class ObjectCloudConfig:
    """Parameters of the object point-cloud pipeline (metres, pixels)."""

    num_points: int = POINT_CLOUD_SIZE
    sampling: Literal["fps", "random"] = "fps"
    seed: int = 0
    voxel_size_m: float = 0.003
    outlier_neighbors: int = 16
    outlier_std_ratio: float = 2.0
    silhouette: bool = True
    """Apply the shape-from-silhouette filter (step 2)."""
    mask_dilate_px: int = 1
    occlusion_tol_m: float = 0.01
    min_support_views: int = 2
    """A point must lie inside the mask of at least this many views (see :func:`silhouette_filter`)."""
    stride: int = 1
    """Pixel stride when deprojecting the masks (2 quarters the work at full resolution)."""
    min_points: int = 30
    """Fewer object points than this after filtering is an error (the object is not visible)."""

    def __post_init__(self) -> None:
        if self.num_points < 1:
            raise ConfigError(f"ObjectCloudConfig.num_points must be >= 1, got {self.num_points}")
        if self.sampling not in ("fps", "random"):
            raise ConfigError(f"ObjectCloudConfig.sampling must be 'fps' or 'random', got {self.sampling!r}")
        if self.voxel_size_m < 0 or self.occlusion_tol_m < 0 or self.mask_dilate_px < 0 or self.stride < 1:
            raise ConfigError("ObjectCloudConfig: voxel_size_m, occlusion_tol_m, mask_dilate_px must be >= 0 and "
                              f"stride >= 1, got {self.voxel_size_m}, {self.occlusion_tol_m}, {self.mask_dilate_px}, "
                              f"{self.stride}")


@dataclass
class ObjectCloud:
    """The result: ``points`` (N, 3) float32, table frame, m, plus the counts after each step."""

    points: np.ndarray
    object: str
    stamp_s: float
    """The oldest capture's time stamp (s)."""
    counts: dict[str, int] = field(default_factory=dict)
    """``fused``, ``silhouette``, ``voxel``, ``outliers`` (points left after each step) and ``per_view``."""
    per_view: dict[str, int] = field(default_factory=dict)
    """Masked points each view contributed."""


def capture_views(cameras: Mapping[str, DepthCamera]) -> dict[str, DepthFrame]:
    """One frame from every camera (the devices' watchdogs refuse stale frames)."""
    if not cameras:
        raise DeviceError("no depth cameras on this rig: the object point cloud needs at least one")
    return {name: cam.capture() for name, cam in cameras.items()}


def _dilate(mask: np.ndarray, px: int) -> np.ndarray:
    if px <= 0:
        return mask

    kernel = np.ones((2 * px + 1, 2 * px + 1), np.uint8)
    return cv2.dilate(mask.astype(np.uint8), kernel).astype(bool)


def silhouette_filter(points: np.ndarray, frames: Mapping[str, DepthFrame], masks: Mapping[str, np.ndarray],
                      dilate_px: int = 1, occlusion_tol_m: float = 0.01, min_support: int = 2) -> np.ndarray:
    """(N,) bool: keep ``points`` (N, 3, table frame) inside the visual hull of the per-view ``masks``.

    Each view votes on each point that projects into its image: *support* if the pixel is inside its
    (dilated) mask; *veto* if it is outside and the view sees the point (valid depth there, not occluded:
    the measured depth is at least the point's depth minus ``occlusion_tol_m``); no vote if it is outside
    but occluded. A point is kept with no veto and at least ``min_support`` supporting views (fewer when
    fewer views have it in their image), so a surface that only one sloppy mask let in - occluded in the
    others - is dropped too.
    """
    n = len(points)
    veto = np.zeros(n, dtype=bool)
    support = np.zeros(n, dtype=int)
    in_image = np.zeros(n, dtype=int)
    for view, f in frames.items():
        m = _dilate(np.asarray(masks[view], dtype=bool), dilate_px)
        k = f.intrinsics
        pc = f.camera_pose.inverse().transform_points(points)
        z = pc[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.rint(k.fx * pc[:, 0] / z + k.cx)
            v = np.rint(k.fy * pc[:, 1] / z + k.cy)
        inside = (z > 1e-6) & (u >= 0) & (u < k.width) & (v >= 0) & (v < k.height)
        idx = np.flatnonzero(inside)
        ui, vi = u[inside].astype(int), v[inside].astype(int)
        in_mask = m[vi, ui]
        measured = f.depth_m[vi, ui]
        sees = (measured > 0) & (measured >= z[inside] - occlusion_tol_m)
        in_image[idx] += 1
        support[idx[in_mask]] += 1
        veto[idx[~in_mask & sees]] = True
    return ~veto & (support >= np.minimum(min_support, np.maximum(in_image, 1)))


def farthest_point_sampling(points: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """Indices (n,) of ``points`` (M, 3), M >= n: a seeded first point, then each next the farthest from those chosen."""
    m = len(points)
    chosen = np.empty(n, dtype=np.int64)
    chosen[0] = int(rng.integers(m))
    pts = np.ascontiguousarray(points, dtype=np.float64)
    diff = pts - pts[chosen[0]]
    dist = np.einsum("ij,ij->i", diff, diff)  # squared distances: same order, no square roots
    for i in range(1, n):
        chosen[i] = int(np.argmax(dist))
        np.subtract(pts, pts[chosen[i]], out=diff)
        np.minimum(dist, np.einsum("ij,ij->i", diff, diff), out=dist)
    return chosen


def sample_fixed(points: np.ndarray, n: int, method: Literal["fps", "random"], seed: int) -> np.ndarray:
    """Exactly ``n`` points (n, 3) from ``points`` (M, 3); with M < n all are kept and some repeated (seeded)."""
    rng = np.random.default_rng(seed)
    m = len(points)
    if m == 0:
        raise ConfigError("sample_fixed: no points to sample from")
    if m < n:
        extra = rng.choice(m, n - m, replace=True)
        return np.concatenate([points, points[extra]])
    idx = farthest_point_sampling(points, n, rng) if method == "fps" else np.sort(rng.choice(m, n, replace=False))
    return points[idx]


def object_point_cloud(frames: Mapping[str, DepthFrame], object_name: str, provider: MaskProvider,
                       config: ObjectCloudConfig | None = None, object_pose=None) -> ObjectCloud:
    """The pipeline of the module docstring on already captured ``frames``."""
    import open3d as o3d  # lazy: open3d loads only where a point cloud is fused

    cfg = config or ObjectCloudConfig()
    if not frames:
        raise DeviceError("object_point_cloud: no camera frames")
    masks = provider.masks(frames, object_name, object_pose)
    per_view: dict[str, int] = {}
    chunks = []
    for view, f in frames.items():
        pts = f.point_cloud(mask=masks[view], stride=cfg.stride)
        per_view[view] = len(pts)
        chunks.append(pts)
    fused = np.concatenate(chunks) if chunks else np.zeros((0, 3))
    counts = {"fused": len(fused)}
    if cfg.silhouette and len(fused):
        fused = fused[silhouette_filter(fused, frames, masks, cfg.mask_dilate_px, cfg.occlusion_tol_m,
                                        cfg.min_support_views)]
    counts["silhouette"] = len(fused)
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(fused.astype(np.float64)))
    if cfg.voxel_size_m > 0 and len(fused):
        pcd = pcd.voxel_down_sample(cfg.voxel_size_m)
    counts["voxel"] = len(pcd.points)
    if cfg.outlier_neighbors > 0 and len(pcd.points) > cfg.outlier_neighbors:
        pcd, _ = pcd.remove_statistical_outlier(nb_neighbors=cfg.outlier_neighbors, std_ratio=cfg.outlier_std_ratio)
    pts = np.asarray(pcd.points)
    counts["outliers"] = len(pts)
    if len(pts) < cfg.min_points:
        raise DeviceError(f"object {object_name!r}: only {len(pts)} points left after filtering (per view: {per_view}); "
                          f"fewer than min_points={cfg.min_points}: is it visible and is the mask right?")
    order = np.lexsort(pts.T[::-1])  # open3d's voxel order is not part of its contract: sort for determinism
    sampled = sample_fixed(pts[order], cfg.num_points, cfg.sampling, cfg.seed)
    stamp = min(f.stamp_s for f in frames.values())
    return ObjectCloud(sampled.astype(np.float32), object_name, stamp, counts, per_view)


def perceive_object(rig: Rig, object_name: str, provider: MaskProvider | None = None,
                    config: ObjectCloudConfig | None = None) -> ObjectCloud:
    """Capture every camera of ``rig`` and return the cloud of ``object_name``. The default provider is
    segmentation where every camera segments (simulation), else the depth-cluster default around the
    tracked pose."""
    frames = capture_views(rig.cameras)
    if provider is None:
        segmenting = all(cam.has_segmentation for cam in rig.cameras.values())
        provider = SegmentationMasks() if segmenting else DepthClusterMasks()
    tracked = rig.tracker.read()[object_name]
    return object_point_cloud(frames, object_name, provider, config, tracked.pose)

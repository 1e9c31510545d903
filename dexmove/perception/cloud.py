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

from hardware.errors import ConfigError, DeviceError, ObjectNotVisibleError
from hardware.interfaces import DepthCamera
from hardware.rig import Rig
from hardware.types import DepthFrame, PixelBox, clip_box

from ..data.schema import POINT_CLOUD_SIZE
from .masks import DepthClusterMasks, MaskProvider, SegmentationMasks

__all__ = ["ObjectCloud", "ObjectCloudConfig", "capture_views", "farthest_point_sampling", "object_point_cloud",
           "object_rois", "perceive_object", "sample_fixed", "silhouette_filter"]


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
    roi_margin_m: float | None = 0.03
    """:func:`perceive_object` reads each camera only in the box where the object's scene-model bounding
    box, grown by this much (tracking error, motion), projects; None: whole frames (and always without a
    scene model of the object)."""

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


def capture_views(cameras: Mapping[str, DepthCamera],
                  rois: Mapping[str, PixelBox | None] | None = None) -> dict[str, DepthFrame]:
    """One geometry frame (depth, segmentation; colour where it comes free) from every camera, each read in
    its ``rois`` box where given (the devices' watchdogs refuse stale frames)."""
    if not cameras:
        raise DeviceError("no depth cameras on this rig: the object point cloud needs at least one")
    rois = rois or {}
    return {name: cam.capture_geometry(rois.get(name)) for name, cam in cameras.items()}


ROI_PAD_PX = 6
"""Pixels added around a projected box (rounding, the dilation of masks)."""


def object_rois(cameras: Mapping[str, DepthCamera], corners: np.ndarray) -> dict[str, PixelBox | None]:
    """Per camera the pixel box that holds ``corners`` (K, 3, table frame, m) as projected, padded by
    :data:`ROI_PAD_PX`; None (the whole frame) where a corner lies behind the camera."""
    out: dict[str, PixelBox | None] = {}
    for name, cam in cameras.items():
        k = cam.intrinsics
        pc = cam.camera_pose.inverse().transform_points(corners)
        if np.any(pc[:, 2] <= 1e-3):
            out[name] = None
            continue
        u = k.fx * pc[:, 0] / pc[:, 2] + k.cx
        v = k.fy * pc[:, 1] / pc[:, 2] + k.cy
        box = (int(np.floor(u.min())) - ROI_PAD_PX, int(np.floor(v.min())) - ROI_PAD_PX,
               int(np.ceil(u.max())) + ROI_PAD_PX + 1, int(np.ceil(v.max())) + ROI_PAD_PX + 1)
        out[name] = clip_box(box, k.width, k.height)  # out of view: one pixel, nothing seen
    return out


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
    others - is dropped too. A view whose mask is empty (the mask source missed the object there) does not
    vote at all.
    """
    n = len(points)
    veto = np.zeros(n, dtype=bool)
    support = np.zeros(n, dtype=int)
    in_image = np.zeros(n, dtype=int)
    for view, f in frames.items():
        m = np.asarray(masks[view], dtype=bool)
        if not m.any():  # the view did not find the object (a missed mask): it abstains rather than veto all
            continue
        m = _dilate(m, dilate_px)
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
    """Indices (n,) of ``points`` (M, 3), M >= n: a seeded first point, then each next the farthest from
    those chosen (open3d's farthest-point down-sampling). The seeded first point comes first, the rest in
    the order of ``points`` (a network's own sampling that starts at index 0 starts at the seeded point)."""
    import open3d as o3d  # lazy: open3d loads only where a point cloud is fused

    pts = np.ascontiguousarray(points, dtype=np.float64)
    m = len(pts)
    start = int(rng.integers(m))
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    picked = np.asarray(pcd.farthest_point_down_sample(n, start).points)
    rows = np.dtype((np.void, pts.dtype.itemsize * 3))
    chosen = np.flatnonzero(np.isin(pts.view(rows).ravel(), picked.view(rows).ravel()))
    if len(chosen) != n:  # repeated points in the input: the set does not name its indices, choose them here
        return _farthest_point_indices(pts, n, start)
    return np.concatenate([[start], chosen[chosen != start]])


def _farthest_point_indices(pts: np.ndarray, n: int, start: int) -> np.ndarray:
    """The same choice as :func:`farthest_point_sampling` in NumPy, in the order chosen ((n,) indices)."""
    chosen = np.empty(n, dtype=np.int64)
    chosen[0] = start
    diff = pts - pts[start]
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
        raise ObjectNotVisibleError(f"object {object_name!r}: only {len(pts)} points left after filtering (per view: {per_view}); "
                          f"fewer than min_points={cfg.min_points}: is it visible and is the mask right?")
    order = np.lexsort(pts.T[::-1])  # open3d's voxel order is not part of its contract: sort for determinism
    sampled = sample_fixed(pts[order], cfg.num_points, cfg.sampling, cfg.seed)
    stamp = min(f.stamp_s for f in frames.values())
    return ObjectCloud(sampled.astype(np.float32), object_name, stamp, counts, per_view)


def perceive_object(rig: Rig, object_name: str, provider: MaskProvider | None = None,
                    config: ObjectCloudConfig | None = None) -> ObjectCloud:
    """Capture every camera of ``rig`` and return the cloud of ``object_name``. The default provider is
    segmentation where every camera segments (simulation), else the depth-cluster default around the
    tracked pose. With the object in the rig's scene model, each camera is read only around where the
    object is (``config.roi_margin_m``)."""
    cfg = config or ObjectCloudConfig()
    tracked = rig.tracker.read()[object_name]
    rois = None
    if cfg.roi_margin_m is not None and rig.scene is not None and object_name in rig.scene.object_names:
        lo, hi = (np.asarray(b, float) for b in rig.scene.object(object_name).local_bounds())
        lo, hi = lo - cfg.roi_margin_m, hi + cfg.roi_margin_m
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        rois = object_rois(rig.cameras, tracked.pose.transform_points(corners))
    frames = capture_views(rig.cameras, rois)
    if provider is None:
        segmenting = all(cam.has_segmentation for cam in rig.cameras.values())
        provider = SegmentationMasks() if segmenting else DepthClusterMasks()
    return object_point_cloud(frames, object_name, provider, cfg, tracked.pose)

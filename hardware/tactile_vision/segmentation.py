"""Marker segmentation (paper Appx. A.2): adaptive thresholding, blob centroids, matching to the layout.

The white markers are the brightest small structures of the image; an adaptive (local mean) threshold
separates them from the smoothly lit elastomer whatever the illumination gradient. Blobs are matched
one-to-one to the 33 markers' expected pixels (:attr:`SensorModel.marker_px`); a marker without a blob
within ``match_radius_px`` is reported missing, never invented.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class SegmentationConfig:
    block_size_px: int = 41
    """Neighbourhood (odd, px) of the adaptive threshold's local mean."""
    offset_gray: float = 20.0
    """A pixel is marker if it is this many gray levels above its local mean."""
    min_area_px: int = 12
    max_area_px: int = 900
    match_radius_px: float = 10.0
    """Largest distance (px) between a blob and a marker's expected pixel for a match."""

    def __post_init__(self) -> None:
        if self.block_size_px < 3 or self.block_size_px % 2 == 0:
            raise ValueError(f"SegmentationConfig.block_size_px must be odd and >= 3, got {self.block_size_px}")
        if not 0 < self.min_area_px < self.max_area_px:
            raise ValueError(f"SegmentationConfig: need 0 < min_area_px < max_area_px, got "
                             f"{self.min_area_px}, {self.max_area_px}")


@dataclass(frozen=True)
class Blobs:
    """Segmented bright blobs: ``centroids_px`` (N, 2) (u, v), ``areas_px`` (N,), ``mask`` (H, W) bool."""

    centroids_px: np.ndarray
    areas_px: np.ndarray
    mask: np.ndarray


def segment_markers(image: np.ndarray, config: SegmentationConfig | None = None) -> Blobs:
    """Adaptive-threshold segmentation of a (H, W) uint8 image; intensity-weighted blob centroids."""
    cfg = config or SegmentationConfig()
    binary = cv2.adaptiveThreshold(image, 255, cv2.ADAPTIVE_THRESH_MEAN_C, cv2.THRESH_BINARY,
                                   cfg.block_size_px, -cfg.offset_gray)
    binary = cv2.morphologyEx(binary, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    n, labels, stats, _ = cv2.connectedComponentsWithStats(binary, connectivity=8)
    areas = stats[1:, cv2.CC_STAT_AREA]
    keep = np.flatnonzero((areas >= cfg.min_area_px) & (areas <= cfg.max_area_px)) + 1
    img = image.astype(np.float32)
    cents = []
    for k in keep:
        x, y, w, h = stats[k, :4]
        sub = img[y:y + h, x:x + w]
        wgt = (labels[y:y + h, x:x + w] == k) * np.maximum(sub - sub.min(), 0.0)
        s = wgt.sum()
        yy, xx = np.mgrid[y:y + h, x:x + w]
        cents.append(((wgt * xx).sum() / s, (wgt * yy).sum() / s) if s > 0 else (x + w / 2.0, y + h / 2.0))
    centroids = np.array(cents, dtype=float).reshape(-1, 2)
    return Blobs(centroids, stats[keep, cv2.CC_STAT_AREA].astype(int), binary > 0)


def match_to_layout(blobs: Blobs, expected_px: np.ndarray, match_radius_px: float) -> tuple[np.ndarray, np.ndarray]:
    """One-to-one greedy matching of blobs to expected marker pixels.

    Returns ``positions_px`` (M, 2) (the expected pixel where unmatched) and ``found`` (M,) bool.
    """
    expected_px = np.asarray(expected_px, dtype=float)
    m = len(expected_px)
    pos = expected_px.copy()
    found = np.zeros(m, dtype=bool)
    if len(blobs.centroids_px) == 0:
        return pos, found
    d = np.linalg.norm(expected_px[:, None, :] - blobs.centroids_px[None, :, :], axis=2)
    order = np.argsort(d, axis=None)
    used = np.zeros(d.shape[1], dtype=bool)
    for flat in order:
        i, j = divmod(int(flat), d.shape[1])
        if d[i, j] > match_radius_px:
            break
        if found[i] or used[j]:
            continue
        found[i], used[j] = True, True
        pos[i] = blobs.centroids_px[j]
    return pos, found

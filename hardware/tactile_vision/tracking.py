"""Marker displacement against the reference frame (paper Appx. A.2).

Two trackers with one interface, ``set_reference(image, points)`` then ``track(image)`` ->
``(points (N, 2) px, ok (N,) bool)``; both always measure against the *reference* frame (no drift
accumulates from frame-to-frame chaining):

* :class:`SparseLKTracker` - pyramidal Lucas-Kanade at the marker centroids only; the previous
  result seeds each search (``OPTFLOW_USE_INITIAL_FLOW``), so large displacements are found with a
  small window and few pyramid levels. The fast path. (OpenCV's Python binding cannot take a prebuilt
  reference pyramid, so both pyramids are built per call; at 640x480 that is a fraction of a ms.)
* :class:`FarnebackTracker` - dense Farneback optical flow (as in the paper) between the reference and
  the current frame, at a reduced resolution, sampled at the marker centroids.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class LKConfig:
    window_px: int = 15
    """Side (px) of the Lucas-Kanade search window."""
    pyramid_levels: int = 0
    """0 = no pyramid: the previous result seeds the search, which is enough at 120 fps."""
    max_iterations: int = 20
    epsilon_px: float = 0.01
    max_error: float = 40.0
    """Largest mean absolute patch difference (gray levels) for a marker to count as tracked."""

    def __post_init__(self) -> None:
        if self.window_px < 5:
            raise ValueError(f"LKConfig.window_px must be >= 5, got {self.window_px}")
        if not 0 <= self.pyramid_levels <= 6:
            raise ValueError(f"LKConfig.pyramid_levels must be in [0, 6], got {self.pyramid_levels}")


class SparseLKTracker:
    """Pyramidal Lucas-Kanade from the reference frame to the current one, at N points."""

    def __init__(self, config: LKConfig | None = None):
        self.config = config or LKConfig()
        c = self.config
        self._win = (c.window_px, c.window_px)
        self._criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, c.max_iterations, c.epsilon_px)
        self._ref: np.ndarray | None = None
        self._ref_pts: np.ndarray | None = None
        self._guess: np.ndarray | None = None

    def set_reference(self, image: np.ndarray, points_px: np.ndarray) -> None:
        """Reference (H, W) uint8 image and the marker points (N, 2) in it."""
        pts = np.asarray(points_px, dtype=float).reshape(-1, 2)
        h, w = image.shape[:2]
        # Work in the markers' bounding box (plus the search range): the rest of the image is not needed.
        m = self.config.window_px + 16  # window plus the largest expected displacement
        x0, y0 = max(0, int(pts[:, 0].min()) - m), max(0, int(pts[:, 1].min()) - m)
        x1, y1 = min(w, int(pts[:, 0].max()) + m + 1), min(h, int(pts[:, 1].max()) + m + 1)
        self._roi = (slice(y0, y1), slice(x0, x1))
        self._offset = np.array([x0, y0], np.float32)
        self._ref = np.ascontiguousarray(image[self._roi])
        self._ref_pts = np.ascontiguousarray(pts - self._offset, dtype=np.float32).reshape(-1, 1, 2)
        self._guess = self._ref_pts.copy()

    def shift_reference_points(self, points_px: np.ndarray) -> None:
        """Replace the reference points (drift handling) without rebuilding anything else."""
        self._ref_pts = np.ascontiguousarray(np.asarray(points_px).reshape(-1, 2) - self._offset,
                                             dtype=np.float32).reshape(-1, 1, 2)

    def track(self, image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self._ref is None:
            raise RuntimeError("SparseLKTracker: set_reference() first")
        pts, status, err = cv2.calcOpticalFlowPyrLK(
            self._ref, np.ascontiguousarray(image[self._roi]), self._ref_pts, self._guess.copy(), winSize=self._win,
            maxLevel=self.config.pyramid_levels, criteria=self._criteria, flags=cv2.OPTFLOW_USE_INITIAL_FLOW)
        ok = (status.ravel() == 1) & (err.ravel() <= self.config.max_error)
        h, w = self._ref.shape[:2]
        p = pts.reshape(-1, 2)
        ok &= (p[:, 0] >= 0) & (p[:, 0] <= w - 1) & (p[:, 1] >= 0) & (p[:, 1] <= h - 1)
        # Seed the next search with this result; lost markers restart from their reference position.
        self._guess = np.where(ok[:, None, None], pts, self._ref_pts)
        return p.astype(float) + self._offset, ok


@dataclass(frozen=True)
class FarnebackConfig:
    downscale: int = 2
    """Flow is computed on the image shrunk by this factor (1 = full 640x480)."""
    pyr_scale: float = 0.5
    levels: int = 3
    window_px: int = 13
    iterations: int = 3
    poly_n: int = 5
    poly_sigma: float = 1.1

    def __post_init__(self) -> None:
        if self.downscale < 1:
            raise ValueError(f"FarnebackConfig.downscale must be >= 1, got {self.downscale}")


class FarnebackTracker:
    """Dense Farneback flow (reference -> current) sampled at the reference marker points."""

    def __init__(self, config: FarnebackConfig | None = None):
        self.config = config or FarnebackConfig()
        self._ref: np.ndarray | None = None
        self._ref_pts: np.ndarray | None = None
        self.last_flow: np.ndarray | None = None
        """(H / downscale, W / downscale, 2) the last dense flow, in downscaled pixels."""

    def _shrink(self, image: np.ndarray) -> np.ndarray:
        s = self.config.downscale
        if s == 1:
            return image
        return cv2.resize(image, (image.shape[1] // s, image.shape[0] // s), interpolation=cv2.INTER_AREA)

    def set_reference(self, image: np.ndarray, points_px: np.ndarray) -> None:
        self._ref = self._shrink(image)
        self._ref_pts = np.asarray(points_px, dtype=float).reshape(-1, 2)

    def shift_reference_points(self, points_px: np.ndarray) -> None:
        self._ref_pts = np.asarray(points_px, dtype=float).reshape(-1, 2)

    def track(self, image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self._ref is None:
            raise RuntimeError("FarnebackTracker: set_reference() first")
        c = self.config
        flow = cv2.calcOpticalFlowFarneback(self._ref, self._shrink(image), None, c.pyr_scale, c.levels,
                                            c.window_px, c.iterations, c.poly_n, c.poly_sigma, 0)
        self.last_flow = flow
        s = c.downscale
        q = ((self._ref_pts + 0.5) / s - 0.5).astype(np.float32)
        sampled = cv2.remap(flow, q[:, 0].reshape(-1, 1), q[:, 1].reshape(-1, 1), cv2.INTER_LINEAR,
                            borderMode=cv2.BORDER_REPLICATE).reshape(-1, 2)
        pts = self._ref_pts + sampled * s
        h, w = image.shape[:2]
        ok = (pts[:, 0] >= 0) & (pts[:, 0] <= w - 1) & (pts[:, 1] >= 0) & (pts[:, 1] <= h - 1)
        return pts, ok

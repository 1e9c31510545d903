"""Marker displacement against the reference frame (paper Appx. A.2).

Two trackers with one interface, ``set_reference(image, points)`` then ``track(image)`` ->
``(points (N, 2) px, ok (N,) bool)``; both always measure against the *reference* frame (no drift
accumulates from frame-to-frame chaining):

* :class:`SparseLKTracker` - pyramidal Lucas-Kanade at the marker centroids only; the previous
  result seeds each search (``OPTFLOW_USE_INITIAL_FLOW``), so large displacements are found with a
  small window and few pyramid levels. The fast path. It runs at full resolution (tracking on a
  half-resolution image doubled the marker error, 0.07 against 0.03 px RMS) but only on a tile around
  each marker: OpenCV's Python binding cannot take a prebuilt reference pyramid, so the reference's
  derivatives are recomputed on every call over the whole image it is given, and the 33 tiles hold a
  fifth of the pixels of the markers' bounding box.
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
    search_px: int = 16
    """Largest marker motion (px) between two processed frames that the tracker follows. Lucas-Kanade
    runs on one tile per marker, ``window_px + 2 search_px + 4`` px square, around its last position (the
    33 tiles hold a fifth of the pixels of the markers' bounding box); a marker found farther than this
    from its last position is reported lost for that frame (and searched for from its reference position
    in the next one)."""

    def __post_init__(self) -> None:
        if self.window_px < 5:
            raise ValueError(f"LKConfig.window_px must be >= 5, got {self.window_px}")
        if not 0 <= self.pyramid_levels <= 6:
            raise ValueError(f"LKConfig.pyramid_levels must be in [0, 6], got {self.pyramid_levels}")
        if not 1 <= self.search_px <= 128:
            raise ValueError(f"LKConfig.search_px must be in [1, 128] px, got {self.search_px}")

    @property
    def tile_px(self) -> int:
        """Side (px) of the square tile that each marker is tracked in."""
        return 2 * self.tile_half_px + 1

    @property
    def tile_half_px(self) -> int:
        """Tile centre to tile edge (px): half window, search range and 2 px for the derivative and the
        bilinear interpolation."""
        return self.window_px // 2 + self.search_px + 2


class SparseLKTracker:
    """Pyramidal Lucas-Kanade from the reference frame to the current one, at N points.

    Each marker is tracked in its own tile (``LKConfig.tile_px`` square): the reference tiles (around
    the reference points) are cut once, the current tiles (around each marker's last position) are cut
    from every frame, and each set is laid out as one grid image (rows x cols tiles, as square as it goes:
    OpenCV pads an image by the window on every side) for one ``calcOpticalFlowPyrLK`` call. Lucas-Kanade reads only the window around each point (plus one pixel
    for the derivative and the interpolation), so as long as that stays inside its tile the result is the
    one on the whole image; OpenCV computes the reference's derivatives over the whole image it is given,
    and the tiles are what makes that cheap."""

    def __init__(self, config: LKConfig | None = None):
        self.config = config or LKConfig()
        c = self.config
        self._win = (c.window_px, c.window_px)
        self._criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, c.max_iterations, c.epsilon_px)
        self._ref: np.ndarray | None = None
        self._ref_image: np.ndarray | None = None
        self._ref_full: np.ndarray | None = None
        self._guess: np.ndarray | None = None

    def set_reference(self, image: np.ndarray, points_px: np.ndarray) -> None:
        """Reference (H, W) uint8 image and the marker points (N, 2) (u, v) px in it."""
        pts = np.asarray(points_px, dtype=float).reshape(-1, 2)
        h, w = image.shape[:2]
        t = self.config.tile_px
        if t > min(h, w):
            raise ValueError(f"SparseLKTracker: the tile ({t} px: window_px + 2 search_px + 4) does not fit the "
                             f"{w}x{h} image; lower LKConfig.search_px")
        self._ref_image = image
        self._ref_full = pts.copy()
        n = len(pts)
        # a grid of rows x cols tiles; OpenCV pads each image by the window, so a squarish grid pads least
        pad = 2 * self.config.window_px
        self._grid = min(((r, -(-n // r)) for r in range(1, n + 1)), key=lambda g: (g[0] * t + pad) * (g[1] * t + pad))
        rows, cols = self._grid
        k = np.arange(rows * cols)
        self._corner = np.stack([k % cols * t, k // cols * t], axis=1)[:n].astype(np.float64)  # tile (u, v) in the grid
        self._cells = np.zeros((rows * cols, 2), np.intp)
        self._max_origin = np.array([w - t, h - t], np.intp)
        o = self._origins(pts)
        self._ref = self._cut(image, o)
        self._ref_pts = self._local(pts, o)
        self._guess = pts.copy()

    def _cut(self, image: np.ndarray, origins: np.ndarray) -> np.ndarray:
        """The grid image (rows * tile, cols * tile) uint8 of the tiles of ``image`` (H, W) at ``origins``
        (N, 2) (spare grid cells repeat the last tile)."""
        rows, cols = self._grid
        t = self.config.tile_px
        o = self._cells
        o[:len(origins)] = origins
        o[len(origins):] = origins[-1]
        h, w = image.shape
        windows = np.ndarray((h - t + 1, w - t + 1, t, t), np.uint8, buffer=image, strides=image.strides * 2)
        tiles = windows[o[:, 1], o[:, 0]].reshape(rows, cols, t, t)  # one copy of the tiles' pixels
        return np.ascontiguousarray(tiles.transpose(0, 2, 1, 3)).reshape(rows * t, cols * t)

    def _origins(self, pts: np.ndarray) -> np.ndarray:
        """(N, 2) int: the top-left pixels (u, v) of the tiles centred on ``pts``, kept inside the image."""
        o = (pts + (0.5 - self.config.tile_half_px)).astype(np.intp)  # rounded (the points are >= 0)
        return np.minimum(np.maximum(o, 0, out=o), self._max_origin, out=o)

    def _local(self, pts: np.ndarray, origins: np.ndarray) -> np.ndarray:
        """Image points (N, 2) -> (N, 1, 2) float32 in the grid image of the tiles at ``origins``."""
        return (pts - origins + self._corner).astype(np.float32).reshape(-1, 1, 2)

    def shift_reference_points(self, points_px: np.ndarray) -> None:
        """Replace the reference points (drift handling): the reference tiles are cut again around them."""
        guess = self._guess
        self.set_reference(self._ref_image, points_px)
        self._guess = guess

    def track(self, image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The points (N, 2) px in ``image`` (H, W) uint8 and which were tracked (N,) bool."""
        if self._ref is None:
            raise RuntimeError("SparseLKTracker: set_reference() first")
        c = self.config
        t = c.tile_px
        o = self._origins(self._guess)
        pts, status, err = cv2.calcOpticalFlowPyrLK(
            self._ref, self._cut(image, o), self._ref_pts, self._local(self._guess, o), winSize=self._win,
            maxLevel=c.pyramid_levels, criteria=self._criteria, flags=cv2.OPTFLOW_USE_INITIAL_FLOW)
        p = pts.reshape(-1, 2) - self._corner  # float64, in each tile
        # the window (and the pixel beyond it that the interpolation reads) must lie inside the tile
        lo, hi = c.window_px // 2, t - 2 - c.window_px // 2
        ok = (status.ravel() == 1) & (err.ravel() <= c.max_error) & np.all((p >= lo) & (p <= hi), axis=1)
        p += o
        # Seed the next search with this result; lost markers restart from their reference position.
        self._guess = np.where(ok[:, None], p, self._ref_full)
        return p, ok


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

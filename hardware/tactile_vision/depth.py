"""Depth from brightness (paper Appx. A.2): marker inpainting, the calibrated lookup table, indentation.

Pressing the elastomer changes how much of the LED light the (semi-transparent, black-coated) surface
sends back to the camera, so the brightness change at a pixel encodes the local indentation. To cancel
the LEDs' illumination gradient the lookup table is keyed by the **relative** grayscale difference of
the inpainted images, ``rel = I / I_ref - 1`` (the grayscale difference divided by the reference
brightness at that pixel), and maps it to indentation depth (m). The table is calibrated by pressing a
2 mm diameter sphere to known depths (``dexmove tactile calibrate``) and stored as JSON::

    {"format": "dexmove-tactile-lut", "version": 1, "relative_difference": [...], "depth_mm": [...],
     "indenter_diameter_mm": 2.0, "source": "..."}

``relative_difference`` strictly increasing, ``depth_mm`` non-decreasing, both the same length >= 2.

The depth pipeline runs at ``1 / scale`` of the camera resolution: markers are masked (in the
reference at their reference positions, in the current frame at their tracked positions) and inpainted by normalised convolution (the
mean of the unmasked neighbours in a small box), in both the reference and the current image; the
relative difference is smoothed and looked up. The indentation G is found at the peak of the smoothed
difference and refined by a least-squares quadratic fit of the *unsmoothed* depths of the unmasked
pixels around it (which removes the smoothing's bias on sharp indenters and averages the noise); the
full depth map, combined with the reference curved surface, is computed on demand
(:meth:`DepthEstimator.surface_points`).
"""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from ..errors import ConfigError
from .sensor_model import SensorModel

LUT_FORMAT = "dexmove-tactile-lut"
LUT_VERSION = 1


@dataclass(frozen=True)
class DepthLUT:
    """Relative grayscale difference (K,) -> indentation depth (K,) in metres, linearly interpolated."""

    relative_difference: np.ndarray
    depth_m: np.ndarray
    indenter_diameter_m: float = 0.002
    source: str = ""

    def __post_init__(self) -> None:
        x, y = np.asarray(self.relative_difference, float), np.asarray(self.depth_m, float)
        where = f"depth lookup table{' ' + self.source if self.source else ''}"
        if x.ndim != 1 or x.shape != y.shape or len(x) < 2:
            raise ConfigError(f"{where}: relative_difference and depth need the same length >= 2, got "
                              f"{x.shape} and {y.shape}")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
            raise ConfigError(f"{where}: values must be finite")
        if np.any(np.diff(x) <= 0):
            raise ConfigError(f"{where}: relative_difference must be strictly increasing")
        if np.any(np.diff(y) < 0) or y[0] < 0:
            raise ConfigError(f"{where}: depth must be >= 0 and non-decreasing")
        object.__setattr__(self, "relative_difference", x)
        object.__setattr__(self, "depth_m", y)

    def __call__(self, rel: np.ndarray | float) -> np.ndarray:
        """Depth (m) for relative differences (any shape); clamped to the table's range."""
        return np.interp(rel, self.relative_difference, self.depth_m)

    def inverse(self, depth_m: np.ndarray | float) -> np.ndarray:
        """Relative difference for depths (m), where the table is strictly increasing."""
        y, idx = np.unique(self.depth_m, return_index=True)
        return np.interp(depth_m, y, self.relative_difference[idx])

    def to_json(self) -> dict:
        return {"format": LUT_FORMAT, "version": LUT_VERSION,
                "relative_difference": [round(float(v), 7) for v in self.relative_difference],
                "depth_mm": [round(float(v) * 1e3, 6) for v in self.depth_m],
                "indenter_diameter_mm": self.indenter_diameter_m * 1e3, "source": self.source}

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.to_json(), indent=1) + "\n")
        return path

    @classmethod
    def load(cls, path: str | Path) -> DepthLUT:
        path = Path(path)
        try:
            data = json.loads(path.read_text())
        except FileNotFoundError:
            raise ConfigError(f"{path}: depth lookup table not found; make one with `dexmove tactile "
                              f"calibrate --images DIR --out {path.name}`") from None
        except json.JSONDecodeError as exc:
            raise ConfigError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
        if not isinstance(data, dict) or data.get("format") != LUT_FORMAT:
            raise ConfigError(f"{path}: field 'format' must be {LUT_FORMAT!r}, got "
                              f"{data.get('format') if isinstance(data, dict) else type(data).__name__!r}")
        if data.get("version") != LUT_VERSION:
            raise ConfigError(f"{path}: field 'version' is {data.get('version')!r}, this DexMove reads {LUT_VERSION}")
        for key in ("relative_difference", "depth_mm"):
            if not isinstance(data.get(key), list):
                raise ConfigError(f"{path}: field {key!r} must be a list of numbers")
        try:
            return cls(np.array(data["relative_difference"], float), np.array(data["depth_mm"], float) * 1e-3,
                       float(data.get("indenter_diameter_mm", 2.0)) * 1e-3, str(path))
        except (TypeError, ValueError) as exc:
            if isinstance(exc, ConfigError):
                raise
            raise ConfigError(f"{path}: bad numbers in the table ({exc})") from None


@dataclass(frozen=True)
class DepthConfig:
    scale: int = 2
    """The depth pipeline works at 1/scale of the camera resolution."""
    inpaint_sigma_px: float = 2.5
    """Size of the inpainting box, side 2 ceil(2 sigma) + 1 (px at 1/scale)."""
    smooth_sigma_px: float = 1.0
    """Gaussian (px at 1/scale) smoothing of the relative difference before the lookup."""
    marker_margin_px: float = 2.5
    """Mask radius beyond a marker's imaged radius (full-resolution px) to cover its blurred edge."""
    peak_window_px: int = 3
    """Half-size (px at 1/scale) of the window of the quadratic fit at the peak; 0 = no fit."""

    def __post_init__(self) -> None:
        if self.scale not in (1, 2, 4):
            raise ValueError(f"DepthConfig.scale must be 1, 2 or 4, got {self.scale}")
        if self.inpaint_sigma_px <= 0 or self.smooth_sigma_px < 0:
            raise ValueError("DepthConfig: inpaint_sigma_px must be > 0 and smooth_sigma_px >= 0")


_PLANES = np.array([[0], [1]])
"""Index of the two work planes, shaped to broadcast against the 33 patch corners."""


def _box(sigma_px: float) -> tuple[int, int]:
    k = 2 * int(np.ceil(2 * sigma_px)) + 1
    return (k, k)


def inpaint_weights(mask: np.ndarray, sigma_px: float) -> tuple[np.ndarray, np.ndarray]:
    """(valid, fill weight) (H, W) float32 for :func:`inpaint_normalized`, cacheable per mask: ``valid``
    is 0 on the mask, the fill weight is ``mask / box-mean(valid)``."""
    valid = (~mask).astype(np.float32)
    k = _box(sigma_px)
    inv_den = 1.0 / np.maximum(cv2.blur(valid, k), 1.0 / (k[0] * k[1]))
    return valid, (inv_den * (1.0 - valid)).astype(np.float32)


def inpaint_normalized(image: np.ndarray, mask: np.ndarray, sigma_px: float,
                       weights: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """Fill ``mask`` (H, W) bool of a float32 ``image`` with the mean of the unmasked pixels in a box of
    side ``2 ceil(2 sigma) + 1`` around each (normalised convolution with a box kernel: O(1) per pixel)."""
    valid, fill_w = weights if weights is not None else inpaint_weights(mask, sigma_px)
    kept = image * valid
    return kept + cv2.blur(kept, _box(sigma_px)) * fill_w


@functools.lru_cache(maxsize=4)
def _design(w: int) -> tuple[np.ndarray, np.ndarray]:
    """The quadratic fit's design matrix A (K, 6) over a (2w + 1)^2 window (K pixels, row-major) and its
    pseudo-inverse (6, K), the least-squares solution when every pixel of the window is used."""
    yy, xx = np.mgrid[-w:w + 1, -w:w + 1]
    x, y = xx.ravel().astype(float), yy.ravel().astype(float)
    A = np.stack([np.ones_like(x), x, y, x * x, x * y, y * y], axis=1)
    return A, np.linalg.solve(A.T @ A, A.T)


class DepthEstimator:
    """Indentation from the brightness change of the inpainted images (see the module docstring).

    The maps (``last_rel``, :meth:`depth_map`) cover the cap's bounding box at 1/scale; pixel
    ``(i, j)`` of a map is centred on the full-resolution pixel :meth:`map_to_image` ``(i, j)``.

    **Per-frame inpainting works on the markers only.** The normalised convolution needs a value only
    where a marker is masked, so each frame the box sums are taken over one small patch per marker
    (the marker's disk plus the box around it, side ``2 (r_max + box // 2) + 1`` map px), all 33 stacked
    into one image for two OpenCV box filters; everywhere else the current image is used as it is. Near the
    map's edge the box counts only pixels inside the map (the whole-map filter reflected the image there).
    The disks are those of :meth:`marker_mask` (``cv2.circle``), each kept inside the map."""

    def __init__(self, model: SensorModel, lut: DepthLUT, config: DepthConfig | None = None):
        self.model = model
        self.lut = lut
        self.config = config or DepthConfig()
        c, s = model.config, self.config.scale
        cx, _ = model.principal_point
        half_w = model.focal_px * c.cap_polar_max_rad + 2
        x0 = max(0, int(np.floor((cx - half_w) / s)) * s)
        x1 = min(c.width_px, int(np.ceil((cx + half_w + 1) / s)) * s)
        self._cols = slice(x0, x1)
        self._origin = np.array([x0, 0.0])
        self.size = ((x1 - x0) // s, c.height_px // s)
        self._map_max = np.array([self.size[0] - 1, self.size[1] - 1])
        vv, uu = np.mgrid[0:self.size[1], 0:self.size[0]]
        fu, fv = self.map_to_image(uu, vv)
        self.cap = model.polar_of_pixels(fu, fv) <= c.cap_polar_max_rad
        self._cap_f = self.cap.astype(np.float32)
        lay = model.layout
        stretch = np.where(lay.polar_rad > 1e-9, lay.polar_rad / np.maximum(np.sin(lay.polar_rad), 1e-12), 1.0)
        r_full = model.focal_px * c.marker_radius_m / c.radius_m * stretch + self.config.marker_margin_px
        self._marker_r = np.maximum(1, np.ceil(r_full / s)).astype(int)
        self._init_patches()
        self._ref_mask: np.ndarray | None = None
        self._ref_bg: np.ndarray | None = None
        self._last_raw: np.ndarray | None = None
        self.last_rel: np.ndarray | None = None
        """(H / scale, W' / scale) float32: the last smoothed relative difference."""
        self.last_image: np.ndarray | None = None
        """(H / scale, W' / scale) float32: the last frame at the pipeline's resolution."""

    def _init_patches(self) -> None:
        """The fixed geometry of the per-marker inpainting (see the class docstring)."""
        w, h = self.size
        k = _box(self.config.inpaint_sigma_px)[0]
        r = self._marker_r
        half = k // 2
        pad = int(r.max()) + half
        side = 2 * pad + 1
        wp = w + 2 * pad
        if np.any(2 * r + 1 > min(w, h)):
            raise ValueError(f"DepthEstimator: markers of radius {int(r.max())} px do not fit the {w}x{h} map")
        disks = []  # (row, column) offsets of each marker's disk from its centre, exactly as cv2.circle fills it
        for rk in r:
            canvas = np.zeros((2 * rk + 1, 2 * rk + 1), np.uint8)
            cv2.circle(canvas, (int(rk), int(rk)), int(rk), 1, -1)
            disks.append(np.argwhere(canvas) - rk)
        owner = np.concatenate([np.full(len(d), i) for i, d in enumerate(disks)])
        dv, du = np.concatenate(disks).T
        self._disk_owner = owner
        self._disk_in_pad = (dv + pad) * wp + du + pad  # + the patch corner's flat index in the padded maps
        # The patches of both work planes are stacked into one (2 * 33 side, side) image; its integral image
        # gives each disk pixel's box sum from four corners, all at fixed places.
        row, col = owner * side + dv + pad, du + pad
        corner = [(row + dy) * (side + 1) + col + dx for dy in (-half, half + 1) for dx in (-half, half + 1)]
        plane = len(r) * side * (side + 1)  # the count plane's patches follow the image plane's
        self._box_corners = np.stack(corner)[:, None, :] + np.array([[0], [plane]])  # (4, 2, M)
        self._side = side
        self._padded_width = wp
        self._centre_lo = np.stack([r, r], axis=1)  # a disk's centre stays this far inside the map
        self._centre_hi = np.stack([w - 1 - r, h - 1 - r], axis=1)
        # scratch planes (2, H + 2 pad, W + 2 pad): 0 the current image with its markers filled in, 1 is 1
        # where a pixel counts for the fill (inside the map, not on a marker)
        self._work = np.zeros((2, h + 2 * pad, wp), np.float32)
        self._work[1, pad:pad + h, pad:pad + w] = 1.0
        self._zeroed = np.zeros(0, np.intp)  # the disk pixels of the last frame (flat, padded map)
        self._raw = np.zeros((h, w), np.float32)
        self._pad = pad

    def _patches(self, corners: np.ndarray) -> np.ndarray:
        """(2 * 33 side, side): the two work planes' patches with their top-left corners at ``corners``
        (33, 2) (column, row; padded map), stacked: the image plane's 33, then the count plane's."""
        wk, t = self._work, self._side
        ch, r, c = wk.strides
        windows = np.ndarray((2, wk.shape[1] - t + 1, wk.shape[2] - t + 1, t, t), np.float32, buffer=wk,
                             strides=(ch, r, c, r, c))
        return windows[_PLANES, corners[:, 1], corners[:, 0]].reshape(-1, t)  # one contiguous copy

    def map_to_image(self, i: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Map pixel (column i, row j) -> full-resolution pixel (u, v) of its centre."""
        s = self.config.scale
        return (np.asarray(i) + 0.5) * s - 0.5 + self._origin[0], (np.asarray(j) + 0.5) * s - 0.5

    def image_to_map(self, points_px: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Full-resolution pixels (N, 2) -> the nearest map pixel (columns (N,), rows (N,)), clipped."""
        q = self.map_pixels(points_px)
        return q[:, 0], q[:, 1]

    def map_pixels(self, points_px: np.ndarray) -> np.ndarray:
        """Full-resolution pixels (N, 2) -> the nearest map pixels (N, 2) int (column, row), clipped."""
        s = self.config.scale
        q = np.rint(np.asarray(points_px, float) * (1.0 / s) + (0.5 - self._origin) / s - 0.5).astype(np.intp)
        return np.minimum(np.maximum(q, 0, out=q), self._map_max, out=q)

    def shrink(self, image: np.ndarray) -> np.ndarray:
        """A (H, W) frame -> the map resolution and extent, float32."""
        crop = image[:, self._cols]
        if self.config.scale == 1:
            return crop.astype(np.float32)
        return cv2.resize(crop, self.size, interpolation=cv2.INTER_AREA).astype(np.float32)

    def marker_mask(self, points_px: np.ndarray, base: np.ndarray | None = None,
                    only: np.ndarray | None = None) -> np.ndarray:
        """Map-sized bool: disks over the markers at ``points_px`` (33, 2) full-res pixels (those in
        ``only`` (33,) bool if given), added to ``base``."""
        m = np.zeros((self.size[1], self.size[0]), np.uint8) if base is None else base.astype(np.uint8)
        qu, qv = self.image_to_map(points_px)
        idx = range(len(qu)) if only is None else np.flatnonzero(only)
        for k in idx:
            cv2.circle(m, (int(qu[k]), int(qv[k])), int(self._marker_r[k]), 1, -1)
        return m.astype(bool)

    def set_reference(self, image: np.ndarray, marker_px: np.ndarray) -> None:
        """Reference (H, W) uint8 frame and its marker centroids (33, 2)."""
        img = self.shrink(image)
        self._ref_mask = self.marker_mask(marker_px)
        self._ref_unmasked = ~self._ref_mask & self.cap  # where the peak fit may use a depth
        bg = inpaint_normalized(img, self._ref_mask, self.config.inpaint_sigma_px)
        self._ref_bg = np.maximum(bg, 1.0)
        self._inv_ref = (self._cap_f / self._ref_bg).astype(np.float32)

    @property
    def last_mask(self) -> np.ndarray:
        """Map-sized bool: the pixels inpainted (in the reference or the current image) in the last frame."""
        if self._last_raw is None:
            raise RuntimeError("DepthEstimator: no frame processed yet")
        return self._ref_mask | ~self._current_unmasked()

    def _current_unmasked(self, rows: slice | None = None, cols: slice | None = None) -> np.ndarray:
        """Map-sized bool (or the window ``rows, cols`` of it): pixels outside the last frame's marker disks."""
        p, (w, h) = self._pad, self.size
        rows, cols = rows or slice(0, h), cols or slice(0, w)
        return self._work[1, rows.start + p:rows.stop + p, cols.start + p:cols.stop + p] > 0

    @property
    def last_raw(self) -> np.ndarray:
        """Map-sized float32: the last relative difference before smoothing."""
        if self._last_raw is None:
            raise RuntimeError("DepthEstimator: no frame processed yet")
        return self._last_raw

    @property
    def reference_background(self) -> np.ndarray:
        """Map-sized: the inpainted reference image."""
        if self._ref_bg is None:
            raise RuntimeError("DepthEstimator: set_reference() first")
        return self._ref_bg

    def relative_difference(self, image: np.ndarray, marker_px: np.ndarray,
                            map_px: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
        """Smoothed ``I / I_ref - 1`` of the inpainted images, 0 outside the cap; also kept in ``last_rel``.
        ``map_px``: :meth:`image_to_map` of ``marker_px`` when the caller has it already."""
        if self._ref_bg is None:
            raise RuntimeError("DepthEstimator: set_reference() first")
        img = self.shrink(image)
        self.last_image = img
        q = self.map_pixels(marker_px) if map_px is None else np.stack(map_px, axis=1)
        centre = np.minimum(np.maximum(q, self._centre_lo), self._centre_hi)
        cu, cv = centre[:, 0], centre[:, 1]
        # The normalised convolution at the current markers' disks: zero them in both work planes,
        # box-sum the patches around them, fill each disk pixel with (sum of the image) / (pixels counted).
        p, (w, h) = self._pad, self.size
        image_plane, count_plane = self._work[0], self._work[1]
        in_pad = (cv * self._padded_width + cu)[self._disk_owner] + self._disk_in_pad
        image_plane[p:p + h, p:p + w] = img
        image_plane.ravel()[in_pad] = 0.0
        count_plane.ravel()[self._zeroed] = 1.0
        count_plane.ravel()[in_pad] = 0.0
        self._zeroed = in_pad
        sums = cv2.integral(self._patches(centre), sdepth=cv2.CV_32F).ravel()  # exact: integers < 2^24
        tl, tr, bl, br = sums[self._box_corners]
        box = br - bl
        box -= tr
        box += tl
        image_plane.ravel()[in_pad] = box[0] / np.maximum(box[1], 1.0)
        sig = self.config.smooth_sigma_px
        # the raw map is reused from frame to frame unless it is what the caller gets (no smoothing)
        rel = self._raw if sig > 0 else np.empty_like(self._raw)
        np.multiply(image_plane[p:p + h, p:p + w], self._inv_ref, out=rel)
        rel -= self._cap_f
        self._last_raw = rel
        if sig > 0:
            k = max(3, 2 * int(np.ceil(2 * sig)) + 1)
            rel = cv2.GaussianBlur(rel, (k, k), sig)  # 2 sigma: a 5x5 kernel for sigma 1
        self.last_rel = rel
        return rel

    def peak(self, rel: np.ndarray) -> tuple[float, np.ndarray]:
        """(G in metres, the peak's full-resolution pixel (2,)) of a relative-difference map."""
        _, max_val, _, max_loc = cv2.minMaxLoc(rel)  # rel is 0 outside the cap
        G, (u, v) = float(np.interp(max_val, self.lut.relative_difference, self.lut.depth_m)), max_loc
        fitted = self._fit_peak(u, v) if rel is self.last_rel and G > 0 else None
        # the fit refines the peak; it may not invent depth the smoothed map does not show
        if fitted is not None and 0.5 * G <= fitted[0] <= min(1.5 * G + 1e-4, float(self.lut.depth_m[-1])):
            G, u, v = fitted
        fu, fv = self.map_to_image(u, v)
        return G, np.array([float(fu), float(fv)])

    def _fit_peak(self, u0: int, v0: int) -> tuple[float, float, float] | None:
        """Quadratic fit z = c0 + c1 x + c2 y + c3 x^2 + c4 xy + c5 y^2 of the unmasked depths around
        (u0, v0); (vertex depth, u, v) or None when the fit is not trustworthy."""
        w = self.config.peak_window_px
        h, wd = self._last_raw.shape
        if w <= 0 or not (w <= u0 < wd - w and w <= v0 < h - w):
            return None
        rows, cols = slice(v0 - w, v0 + w + 1), slice(u0 - w, u0 + w + 1)
        ok = self._current_unmasked(rows, cols) & self._ref_unmasked[rows, cols]
        n_ok = int(np.count_nonzero(ok))
        if n_ok < 12:
            return None
        z = np.interp(self._last_raw[rows, cols].ravel(), self.lut.relative_difference, self.lut.depth_m)
        A, solve_all = _design(w)
        if n_ok == ok.size:
            c = solve_all @ z  # the least-squares solution with every pixel in: precomputed
        else:
            wgt = ok.ravel().astype(float)
            try:
                c = np.linalg.solve(A.T @ (A * wgt[:, None]), A.T @ (z * wgt))
            except np.linalg.LinAlgError:
                return None
        c0, c1, c2, c3, c4, c5 = c.tolist()
        det = 4.0 * c3 * c5 - c4 * c4  # of the Hessian [[2 c3, c4], [c4, 2 c5]]
        if det <= 1e-12 or c3 >= 0:  # not a maximum
            return None
        x0, y0 = (c4 * c2 - 2.0 * c5 * c1) / det, (c4 * c1 - 2.0 * c3 * c2) / det
        if abs(x0) > w or abs(y0) > w:
            return None
        g = c0 + c1 * x0 + c2 * y0 + c3 * x0 * x0 + c4 * x0 * y0 + c5 * y0 * y0
        return float(max(g, 0.0)), u0 + x0, v0 + y0

    def sample(self, rel: np.ndarray, points_px: np.ndarray,
               map_px: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
        """Depth (m) at full-resolution pixels (N, 2), nearest pixel of the map (``map_px``: their map pixels,
        when the caller has them)."""
        qu, qv = self.image_to_map(points_px) if map_px is None else map_px
        return self.lut(rel[qv, qu])

    def depth_map(self, rel: np.ndarray | None = None) -> np.ndarray:
        """Map-sized indentation (m) of the last (or given) relative difference."""
        rel = self.last_rel if rel is None else rel
        if rel is None:
            raise RuntimeError("DepthEstimator: no frame processed yet")
        return self.lut(rel) * self.cap

    def map_normals(self) -> np.ndarray:
        """(H', W', 3) the reference surface normal (= viewing ray) of every map pixel, fingertip frame."""
        vv, uu = np.mgrid[0:self.size[1], 0:self.size[0]]
        return self.model.rays(*self.map_to_image(uu, vv))

    def surface_points(self, depth_map_m: np.ndarray) -> np.ndarray:
        """(H', W', 3) the deformed surface in the fingertip frame (m): the reference curved surface (the
        cap sphere, radius r) pushed in along its normal by the indentation."""
        return self.map_normals() * (self.model.config.radius_m - depth_map_m)[..., None]

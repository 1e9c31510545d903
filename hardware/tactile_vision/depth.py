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


class DepthEstimator:
    """Indentation from the brightness change of the inpainted images (see the module docstring).

    The maps (``last_rel``, :meth:`depth_map`) cover the cap's bounding box at 1/scale; pixel
    ``(i, j)`` of a map is centred on the full-resolution pixel :meth:`map_to_image` ``(i, j)``."""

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
        vv, uu = np.mgrid[0:self.size[1], 0:self.size[0]]
        fu, fv = self.map_to_image(uu, vv)
        self.cap = model.polar_of_pixels(fu, fv) <= c.cap_polar_max_rad
        self._cap_f = self.cap.astype(np.float32)
        lay = model.layout
        stretch = np.where(lay.polar_rad > 1e-9, lay.polar_rad / np.maximum(np.sin(lay.polar_rad), 1e-12), 1.0)
        r_full = model.focal_px * c.marker_radius_m / c.radius_m * stretch + self.config.marker_margin_px
        self._marker_r = np.maximum(1, np.ceil(r_full / s)).astype(int)
        self._ref_mask: np.ndarray | None = None
        self._ref_mask_q: np.ndarray | None = None
        self._ref_bg: np.ndarray | None = None
        self._last_raw: np.ndarray | None = None
        self._last_mask: np.ndarray | None = None
        self.last_rel: np.ndarray | None = None
        """(H / scale, W' / scale) float32: the last smoothed relative difference."""
        self.last_image: np.ndarray | None = None
        """(H / scale, W' / scale) float32: the last frame at the pipeline's resolution."""

    def map_to_image(self, i: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Map pixel (column i, row j) -> full-resolution pixel (u, v) of its centre."""
        s = self.config.scale
        return (np.asarray(i) + 0.5) * s - 0.5 + self._origin[0], (np.asarray(j) + 0.5) * s - 0.5

    def image_to_map(self, points_px: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Full-resolution pixels (N, 2) -> the nearest map pixel (columns (N,), rows (N,)), clipped."""
        s = self.config.scale
        q = np.rint((np.asarray(points_px, float) - self._origin + 0.5) / s - 0.5).astype(int)
        return np.clip(q[:, 0], 0, self.size[0] - 1), np.clip(q[:, 1], 0, self.size[1] - 1)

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
        qu, qv = self.image_to_map(marker_px)
        self._ref_mask_q = np.stack([qu, qv], axis=1)
        self._ref_weights = inpaint_weights(self._ref_mask, self.config.inpaint_sigma_px)
        bg = inpaint_normalized(img, self._ref_mask, self.config.inpaint_sigma_px, self._ref_weights)
        self._ref_bg = np.maximum(bg, 1.0)
        self._inv_ref = (self._cap_f / self._ref_bg).astype(np.float32)

    @property
    def last_mask(self) -> np.ndarray:
        """Map-sized bool: the pixels inpainted (in the reference or the current image) in the last frame."""
        if self._last_mask is None:
            raise RuntimeError("DepthEstimator: no frame processed yet")
        return self._last_mask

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
        qu, qv = self.image_to_map(marker_px) if map_px is None else map_px
        moved = (qu != self._ref_mask_q[:, 0]) | (qv != self._ref_mask_q[:, 1])
        if moved.any():
            # each image is inpainted under its own markers: the moved ones leave their reference spot
            cur = self._ref_mask.astype(np.uint8)
            for k in np.flatnonzero(moved):
                cv2.circle(cur, (int(self._ref_mask_q[k, 0]), int(self._ref_mask_q[k, 1])), int(self._marker_r[k]), 0, -1)
            for k in np.flatnonzero(moved):
                cv2.circle(cur, (int(qu[k]), int(qv[k])), int(self._marker_r[k]), 1, -1)
            cur_mask = cur.astype(bool)
            bg = inpaint_normalized(img, cur_mask, self.config.inpaint_sigma_px)
            mask = cur_mask | self._ref_mask  # pixels interpolated in either image
        else:
            mask = self._ref_mask
            bg = inpaint_normalized(img, mask, self.config.inpaint_sigma_px, self._ref_weights)
        rel = bg * self._inv_ref - self._cap_f
        self._last_raw, self._last_mask = rel, mask
        sig = self.config.smooth_sigma_px
        if sig > 0:
            k = max(3, 2 * int(np.ceil(2 * sig)) + 1)
            rel = cv2.GaussianBlur(rel, (k, k), sig)  # 2 sigma: a 5x5 kernel for sigma 1
        self.last_rel = rel
        return rel

    def peak(self, rel: np.ndarray) -> tuple[float, np.ndarray]:
        """(G in metres, the peak's full-resolution pixel (2,)) of a relative-difference map."""
        _, max_val, _, max_loc = cv2.minMaxLoc(rel)  # rel is 0 outside the cap
        G, (u, v) = float(self.lut(max_val)), max_loc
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
        sl = (slice(v0 - w, v0 + w + 1), slice(u0 - w, u0 + w + 1))
        ok = ~self._last_mask[sl] & self.cap[sl]
        if ok.sum() < 12:
            return None
        wgt = ok.ravel().astype(float)
        z = self.lut(self._last_raw[sl].ravel()) * wgt
        A = self._design(w)
        try:
            c = np.linalg.solve(A.T @ (A * wgt[:, None]), A.T @ z)
        except np.linalg.LinAlgError:
            return None
        H = np.array([[2 * c[3], c[4]], [c[4], 2 * c[5]]])
        if np.linalg.det(H) <= 1e-12 or H[0, 0] >= 0:  # not a maximum
            return None
        x0, y0 = np.linalg.solve(H, -c[1:3])
        if abs(x0) > w or abs(y0) > w:
            return None
        g = c[0] + c[1] * x0 + c[2] * y0 + c[3] * x0 * x0 + c[4] * x0 * y0 + c[5] * y0 * y0
        return float(max(g, 0.0)), u0 + float(x0), v0 + float(y0)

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

    @staticmethod
    @functools.lru_cache(maxsize=4)
    def _design(w: int) -> np.ndarray:
        yy, xx = np.mgrid[-w:w + 1, -w:w + 1]
        x, y = xx.ravel().astype(float), yy.ravel().astype(float)
        return np.stack([np.ones_like(x), x, y, x * x, x * y, y * y], axis=1)

    def map_normals(self) -> np.ndarray:
        """(H', W', 3) the reference surface normal (= viewing ray) of every map pixel, fingertip frame."""
        vv, uu = np.mgrid[0:self.size[1], 0:self.size[0]]
        return self.model.rays(*self.map_to_image(uu, vv))

    def surface_points(self, depth_map_m: np.ndarray) -> np.ndarray:
        """(H', W', 3) the deformed surface in the fingertip frame (m): the reference curved surface (the
        cap sphere, radius r) pushed in along its normal by the indentation."""
        return self.map_normals() * (self.model.config.radius_m - depth_map_m)[..., None]

"""Synthetic tactile sensor images with ground truth (for tests, calibration and benchmarks).

The image model, per pixel of the fisheye view of the cap (:class:`~hardware.tactile_vision.SensorModel`):

``I = L(u, v) * (a_bg + h(d))`` on the elastomer, ``L * a_marker`` on a marker dot (anti-aliased),
``L * a_shell`` beyond the cap; then Gaussian optical blur, Gaussian sensor noise and 8-bit rounding.

* ``L`` - the LED illumination: a linear gradient across the image and radial vignetting;
* ``d`` - the local indentation (m) of the surface point seen by the pixel: the deepest over the
  presses; a **sphere** indenter (e.g. the 2 mm calibration sphere) gives the exact sphere-cap
  intersection, a **flat** indenter ``max(0, delta - r (1 - cos theta))`` (the simulator's model);
* ``h(d) = h_max (1 - exp(-d / d0))`` - the brightness gain of the indented elastomer, so the true
  lookup table is ``rel(d) = h(d) / a_bg`` (:meth:`SensorRenderer.true_relative_difference`);
* shear - each press drags the surface tangentially by ``shear_m`` at its centre, spread over the markers
  by a Gaussian in angle (width: the patch's angular radius + ``base_spread_rad``, as in the simulator);
  markers move on the sphere, their true image displacement comes from projecting the moved points.

Occluded markers (``occluded=[k, ...]``) are not painted (dirt, a worn dot): the pipeline must flag them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import cv2
import numpy as np

from hardware.tactile_layout import NUM_MARKERS
from hardware.tactile_vision import SensorModel

IndenterShape = Literal["sphere", "flat"]


@dataclass(frozen=True)
class Indenter:
    shape: IndenterShape = "sphere"
    diameter_m: float = 0.002
    """Sphere diameter (m); ignored for a flat indenter."""

    def __post_init__(self) -> None:
        if self.shape not in ("sphere", "flat"):
            raise ValueError(f"Indenter.shape must be 'sphere' or 'flat', got {self.shape!r}")
        if self.shape == "sphere" and self.diameter_m <= 0:
            raise ValueError(f"Indenter.diameter_m must be > 0, got {self.diameter_m}")


@dataclass(frozen=True)
class Press:
    """One indentation: centre ``direction`` (3,) from the cap centre (fingertip frame), ``depth_m`` along
    it, the indenter, and ``shear_m`` (3,) tangential surface displacement at the centre (m)."""

    direction: np.ndarray
    depth_m: float
    indenter: Indenter = field(default_factory=Indenter)
    shear_m: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        d = np.asarray(self.direction, float)
        object.__setattr__(self, "direction", d / np.linalg.norm(d))
        object.__setattr__(self, "shear_m", np.asarray(self.shear_m, float).reshape(3))
        if self.depth_m < 0:
            raise ValueError(f"Press.depth_m must be >= 0, got {self.depth_m}")

    @classmethod
    def at(cls, model: SensorModel, polar_rad: float, azimuth_rad: float, depth_m: float,
           indenter: Indenter | None = None, shear_e1_e2_m: tuple[float, float] = (0.0, 0.0)) -> Press:
        """A press centred at (polar, azimuth) about the sensor axis; shear given in the local
        (e1 = increasing azimuth, e2 = towards the pole) basis there, as for the markers."""
        ds = np.array([np.sin(polar_rad) * np.cos(azimuth_rad), np.sin(polar_rad) * np.sin(azimuth_rad),
                       np.cos(polar_rad)])
        e1s = np.array([-np.sin(azimuth_rad), np.cos(azimuth_rad), 0.0])
        e2s = np.cross(ds, e1s)
        R = model.tilt
        shear = R @ (shear_e1_e2_m[0] * e1s + shear_e1_e2_m[1] * e2s)
        return cls(R @ ds, depth_m, indenter or Indenter(), shear)


@dataclass(frozen=True)
class RenderConfig:
    illumination_gray: float = 230.0
    gradient: float = 0.12
    """Relative brightness change from the image centre to its left/right edge."""
    vignetting: float = 0.25
    """Relative darkening at the cap's rim."""
    albedo_background: float = 0.25
    albedo_marker: float = 0.9
    albedo_shell: float = 0.04
    brightness_gain: float = 0.5
    """h_max: the brightness gain of a deep indentation (fraction of the illumination)."""
    gain_depth_m: float = 0.0015
    """d0 of h(d) (m)."""
    blur_sigma_px: float = 0.8
    noise_std_gray: float = 1.5
    base_spread_rad: float = 0.15


@dataclass(frozen=True)
class RenderedFrame:
    """A synthetic frame and its ground truth.

    ``image`` (H, W) uint8; ``marker_px`` (33, 2) true marker centres; ``displacement_px`` (33, 2) their
    image displacement from the unloaded image; ``shear_m`` (33, 2) tangential marker displacement (m)
    in (e1, e2); ``marker_indentation_m`` (33,); ``indentation_m`` (H, W) per-pixel truth; ``depth_m``
    G, the deepest indentation; ``visible`` (33,) False for occluded markers."""

    image: np.ndarray
    marker_px: np.ndarray
    displacement_px: np.ndarray
    shear_m: np.ndarray
    marker_indentation_m: np.ndarray
    indentation_m: np.ndarray
    depth_m: float
    visible: np.ndarray


class SensorRenderer:
    """Renders :class:`RenderedFrame` s for a sensor model; seeded, deterministic."""

    def __init__(self, model: SensorModel | None = None, config: RenderConfig | None = None, seed: int = 0):
        self.model = model or SensorModel()
        self.config = config or RenderConfig()
        self.rng = np.random.default_rng(seed)
        m, c = self.model, self.config
        h, w = m.config.height_px, m.config.width_px
        vv, uu = np.mgrid[0:h, 0:w].astype(np.float32)
        self._rays = m.rays(uu, vv).astype(np.float32)  # (H, W, 3)
        polar = m.polar_of_pixels(uu, vv)
        self._cap = polar <= m.config.cap_polar_max_rad
        cx, _ = m.principal_point
        grad = 1.0 + c.gradient * (uu - cx) / (w / 2.0)
        vign = 1.0 - c.vignetting * np.clip(polar / m.config.cap_polar_max_rad, 0, 1.5) ** 2
        self.illumination = (c.illumination_gray * grad * vign).astype(np.float32)
        self._px_per_m = m.pole_px_per_m

    def true_relative_difference(self, depth_m: np.ndarray | float) -> np.ndarray:
        """The renderer's truth for the lookup table: rel(d) = h(d) / a_bg."""
        c = self.config
        return c.brightness_gain * (1.0 - np.exp(-np.asarray(depth_m, float) / c.gain_depth_m)) / c.albedo_background

    def _indentation(self, presses: Sequence[Press], normals: np.ndarray) -> np.ndarray:
        r = self.model.config.radius_m
        out = np.zeros(normals.shape[:-1], np.float32)
        for p in presses:
            if p.depth_m <= 0:
                continue
            cos_t = normals @ p.direction.astype(np.float32)
            if p.indenter.shape == "flat":
                ind = np.maximum(0.0, p.depth_m - r * (1.0 - cos_t))
            else:
                rs = 0.5 * p.indenter.diameter_m
                dist = r + rs - p.depth_m  # sphere centre from the cap centre
                b = cos_t * dist
                disc = b * b - dist * dist + rs * rs
                s = b - np.sqrt(np.maximum(disc, 0.0))
                ind = np.where((disc >= 0) & (cos_t > 0), np.clip(r - s, 0.0, p.depth_m), 0.0)
            np.maximum(out, ind.astype(np.float32), out=out)
        return out

    def _patch_rad(self, p: Press) -> float:
        r = self.model.config.radius_m
        rs = r if p.indenter.shape == "flat" else 0.5 * p.indenter.diameter_m
        return float(np.sqrt(2.0 * rs * p.depth_m) / r)

    def marker_state(self, presses: Sequence[Press]) -> tuple[np.ndarray, np.ndarray]:
        """Moved marker directions (33, 3) (fingertip frame) and tangential shear (33, 2) m in (e1, e2)."""
        lay = self.model.layout
        r = self.model.config.radius_m
        moved = np.zeros((NUM_MARKERS, 3))
        for p in presses:
            if not np.any(p.shear_m):
                continue
            theta = np.arccos(np.clip(lay.normals @ p.direction, -1, 1))
            sigma = self._patch_rad(p) + self.config.base_spread_rad
            wgt = np.exp(-0.5 * (theta / sigma) ** 2)
            s_t = p.shear_m[None, :] - (lay.normals @ p.shear_m)[:, None] * lay.normals
            moved += wgt[:, None] * s_t
        shear = np.stack([np.sum(moved * lay.e1, 1), np.sum(moved * lay.e2, 1)], axis=1)
        dirs = lay.normals + moved / r
        return dirs / np.linalg.norm(dirs, axis=1, keepdims=True), shear

    def render(self, presses: Sequence[Press] = (), occluded: Sequence[int] = (), noise: bool = True) -> RenderedFrame:
        m, c = self.model, self.config
        ind = self._indentation(presses, self._rays)
        albedo = c.albedo_background + c.brightness_gain * (1.0 - np.exp(-ind / c.gain_depth_m))
        dirs, shear = self.marker_state(presses)
        marker_px = m.project(dirs)
        visible = np.ones(NUM_MARKERS, bool)
        visible[list(occluded)] = False
        r = m.config.radius_m
        rm = m.config.marker_radius_m
        edge_m = 1.0 / self._px_per_m  # anti-aliasing ramp: about one pixel
        half = int(np.ceil(m.focal_px * rm / r * 1.4 + 3))
        h, w = ind.shape
        for k in np.flatnonzero(visible):
            u0, v0 = np.rint(marker_px[k]).astype(int)
            ys, ye = max(0, v0 - half), min(h, v0 + half + 1)
            xs, xe = max(0, u0 - half), min(w, u0 + half + 1)
            if ys >= ye or xs >= xe:
                continue
            dist = np.linalg.norm(self._rays[ys:ye, xs:xe] - dirs[k].astype(np.float32), axis=-1) * r
            cov = np.clip((rm - dist) / edge_m + 0.5, 0.0, 1.0)
            sub = albedo[ys:ye, xs:xe]
            albedo[ys:ye, xs:xe] = sub * (1.0 - cov) + c.albedo_marker * cov
        albedo = np.where(self._cap, albedo, c.albedo_shell)
        img = self.illumination * albedo
        if c.blur_sigma_px > 0:
            img = cv2.GaussianBlur(img, (0, 0), c.blur_sigma_px)
        if noise and c.noise_std_gray > 0:
            img = img + self.rng.normal(0.0, c.noise_std_gray, img.shape).astype(np.float32)
        image = np.clip(np.rint(img), 0, 255).astype(np.uint8)
        marker_ind = self._indentation(presses, dirs)
        return RenderedFrame(image=image, marker_px=marker_px, displacement_px=marker_px - m.marker_px,
                             shear_m=shear, marker_indentation_m=marker_ind.astype(float), indentation_m=ind,
                             depth_m=float(ind[self._cap].max()), visible=visible)

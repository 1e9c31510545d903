"""Geometry and optics of the vision-based tactile fingertip (paper Appx. A.1).

The sensor is a curved elastomer cap - the hemispherical end of the fingertip, radius
``allegro.FINGERTIP_RADIUS_M`` - seen from inside by a monochrome camera (OV9281, 640x480, 120 fps,
single-channel MJPG) through a 160 deg lens. The model puts the camera's centre of projection at the
cap centre (P_TIP) looking along the marker pattern's axis (``tactile_layout``: the fingertip +z tilted
by ``SENSOR_TILT_DEG`` towards the palmar +x) with an equidistant fisheye lens, ``rho = f * alpha``:

* a surface point at polar angle ``alpha`` about the axis and azimuth ``phi`` appears at pixel
  ``(u, v) = (cx + f alpha cos phi, cy + f alpha sin phi)``; ``f`` is chosen so that the vertical field
  of view ``fov_rad`` spans the image height;
* pressing the elastomer moves the surface *radially* (towards the camera), which does not move a
  marker in the image; tangential (shear) displacement does;
* a marker moved by ``(s1, s2)`` metres along its tangent basis ``(e1, e2)`` moves in the image by
  ``J_k @ (s1, s2)`` with ``J_k = [t_img * f alpha / (r sin alpha), -r_img * f / r]`` (``t_img``,
  ``r_img``: the unit tangential and radial image directions at the marker).

Shear on the real sensor is therefore reported in **pole pixels**: the tangential displacement in
metres times ``f / r`` (the image scale at the pole), which removes the lens' foreshortening so that the
same shear gives the same channel value anywhere on the cap. ``TactileScales.shear_displacement_scale_px``
is the full scale in that unit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..allegro import FINGERTIP_RADIUS_M
from ..tactile_layout import GEL_POLAR_MAX_DEG, NUM_MARKERS, SENSOR_TILT_DEG, MarkerLayout, marker_layout


@dataclass(frozen=True)
class SensorModelConfig:
    """The tactile camera and elastomer (defaults: the DexMove fingertip of Appx. A.1)."""

    width_px: int = 640
    height_px: int = 480
    fps: float = 120.0
    fov_rad: float = float(np.deg2rad(160.0))
    """Vertical field of view of the equidistant fisheye lens (rad)."""
    cx_px: float | None = None
    """Principal point (px); None = the image centre."""
    cy_px: float | None = None
    radius_m: float = FINGERTIP_RADIUS_M
    """Radius of the elastomer cap (m)."""
    cap_polar_max_rad: float = float(np.deg2rad(GEL_POLAR_MAX_DEG))
    """Polar angle (rad, about the sensor axis) where the elastomer ends and the shell begins."""
    marker_radius_m: float = 0.0006
    """Radius of the painted marker dots (m)."""

    def __post_init__(self) -> None:
        if self.width_px < 32 or self.height_px < 32:
            raise ValueError(f"SensorModelConfig: image {self.width_px}x{self.height_px} px is too small (>= 32x32)")
        if not 0 < self.fov_rad < np.pi * 1.2:
            raise ValueError(f"SensorModelConfig.fov_rad must be in (0, 1.2 pi), got {self.fov_rad}")
        for k in ("fps", "radius_m", "cap_polar_max_rad", "marker_radius_m"):
            if getattr(self, k) <= 0:
                raise ValueError(f"SensorModelConfig.{k} must be > 0, got {getattr(self, k)}")


@dataclass(frozen=True)
class SensorModel:
    """Projection between the elastomer surface (fingertip frame) and sensor pixels."""

    config: SensorModelConfig = field(default_factory=SensorModelConfig)

    @cached_property
    def focal_px(self) -> float:
        """f (px per rad of polar angle)."""
        return 0.5 * self.config.height_px / (0.5 * self.config.fov_rad)

    @property
    def principal_point(self) -> tuple[float, float]:
        c = self.config
        return (c.cx_px if c.cx_px is not None else (c.width_px - 1) / 2.0,
                c.cy_px if c.cy_px is not None else (c.height_px - 1) / 2.0)

    @property
    def pole_px_per_m(self) -> float:
        """Image scale at the pole, f / r (px per metre of tangential displacement)."""
        return self.focal_px / self.config.radius_m

    @cached_property
    def tilt(self) -> np.ndarray:
        """R (3, 3): sensor frame (z = the marker pattern's axis) -> fingertip frame."""
        t = np.deg2rad(SENSOR_TILT_DEG)
        return np.array([[np.cos(t), 0.0, np.sin(t)], [0.0, 1.0, 0.0], [-np.sin(t), 0.0, np.cos(t)]])

    @cached_property
    def layout(self) -> MarkerLayout:
        return marker_layout(self.config.radius_m)

    def project(self, directions: np.ndarray) -> np.ndarray:
        """Unit (or any non-zero) directions (..., 3) from the cap centre, fingertip frame -> pixels (..., 2)."""
        d = np.asarray(directions, dtype=float) @ self.tilt  # into the sensor frame
        d = d / np.linalg.norm(d, axis=-1, keepdims=True)
        alpha = np.arccos(np.clip(d[..., 2], -1.0, 1.0))
        phi = np.arctan2(d[..., 1], d[..., 0])
        cx, cy = self.principal_point
        rho = self.focal_px * alpha
        return np.stack([cx + rho * np.cos(phi), cy + rho * np.sin(phi)], axis=-1)

    def rays(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Pixels -> unit directions (..., 3) in the fingertip frame (the surface normal there)."""
        cx, cy = self.principal_point
        du, dv = np.asarray(u, dtype=float) - cx, np.asarray(v, dtype=float) - cy
        alpha = np.hypot(du, dv) / self.focal_px
        phi = np.arctan2(dv, du)
        d = np.stack([np.sin(alpha) * np.cos(phi), np.sin(alpha) * np.sin(phi), np.cos(alpha)], axis=-1)
        return d @ self.tilt.T

    def ray(self, u: float, v: float) -> np.ndarray:
        """One pixel -> its unit direction (3,) in the fingertip frame: :meth:`rays` for a single pixel,
        in scalar arithmetic (a twentieth of the numpy calls, for the per-frame contact point)."""
        cx, cy = self.principal_point
        du, dv = float(u) - cx, float(v) - cy
        rho = math.hypot(du, dv)
        alpha = rho / self.focal_px
        sa = math.sin(alpha)
        cp, sp = (du / rho, dv / rho) if rho > 0 else (1.0, 0.0)  # arctan2(0, 0) = 0: phi = 0 at the centre
        return self.tilt @ np.array([sa * cp, sa * sp, math.cos(alpha)])

    def polar_of_pixels(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Polar angle (rad) about the sensor axis of pixels (u, v)."""
        cx, cy = self.principal_point
        return np.hypot(np.asarray(u, float) - cx, np.asarray(v, float) - cy) / self.focal_px

    @cached_property
    def marker_px(self) -> np.ndarray:
        """(33, 2) marker centres in the unloaded image (px)."""
        return self.project(self.layout.normals)

    @cached_property
    def marker_jacobians(self) -> np.ndarray:
        """(33, 2, 2) J_k: image displacement (px) per tangential displacement (m) along (e1_k, e2_k)."""
        lay = self.layout
        alpha, phi = lay.polar_rad, lay.azimuth_rad
        f, r = self.focal_px, self.config.radius_m
        t_img = np.stack([-np.sin(phi), np.cos(phi)], axis=1)
        r_img = np.stack([np.cos(phi), np.sin(phi)], axis=1)
        ratio = np.where(alpha > 1e-9, alpha / np.maximum(np.sin(alpha), 1e-12), 1.0)
        J = np.empty((NUM_MARKERS, 2, 2))
        J[:, :, 0] = t_img * (f * ratio / r)[:, None]
        J[:, :, 1] = -r_img * (f / r)
        return J

    @cached_property
    def image_to_tangent_pole_px(self) -> np.ndarray:
        """(33, 2, 2) M_k = (f / r) J_k^-1: image displacement (px) -> tangential shear in pole pixels, (e1, e2)."""
        return self.pole_px_per_m * np.linalg.inv(self.marker_jacobians)

    def cap_mask(self, scale: int = 1) -> np.ndarray:
        """(H / scale, W / scale) bool: pixels that see the elastomer (polar angle <= cap_polar_max_rad)."""
        c = self.config
        h, w = c.height_px // scale, c.width_px // scale
        vv, uu = np.mgrid[0:h, 0:w]
        u, v = (uu + 0.5) * scale - 0.5, (vv + 0.5) * scale - 0.5
        return self.polar_of_pixels(u, v) <= c.cap_polar_max_rad

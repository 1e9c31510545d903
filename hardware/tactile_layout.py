"""Geometry of the fingertip tactile sensor and the normalisation of the tactile vector field V.

Shared by the simulated tactile model, the image-processing pipeline and recorded demonstrations so
that one TaFo-Net consumes all three.

**Fingertip frame.** Origin at the centre of the curved elastomer's hemispherical cap (the ``tip``
site of the simulated hand: eq. (4)'s P_TIP), +z along the distal link, pointing out of the finger;
+x towards the finger's palmar side (the direction it flexes), +y = z x x.

**Markers.** v = 33 markers on the cap of radius r, in rings about the *sensor axis* (the fingertip's
+z tilted by ``SENSOR_TILT_DEG`` towards +x, so the pattern covers the tip and the palmar pad that
touches objects): 1 at the pole, 8 at 22.5 deg, 12 at 45 deg and 12 at 67.5 deg polar angle. Marker k has a unit outward normal ``n_k`` and a tangent
basis ``(e1_k, e2_k)``: ``e1`` the direction of increasing azimuth, ``e2 = n x e1`` (towards the pole);
at the pole (azimuth 0) ``e1 = +y`` and ``e2`` points to -x (both in the tilted sensor frame). Shear direction channels are (cos, sin) of the
tangential shear in that basis.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .allegro import FINGERTIP_RADIUS_M

NUM_MARKERS = 33
"""v in the paper: markers per finger."""
NUM_CHANNELS = 4
"""Channels of V: shear direction x, shear direction y, shear magnitude, normal."""
RING_POLAR_DEG = (0.0, 22.5, 45.0, 67.5)
RING_COUNTS = (1, 8, 12, 12)
SENSOR_TILT_DEG = 30.0
"""Tilt (deg) of the marker pattern's axis from the fingertip +z towards the palmar +x."""
GEL_POLAR_MAX_DEG = 78.0
"""Polar angle (deg, about the sensor axis) where the elastomer ends and the rigid shell begins: the
sensor's camera sees indentation only inside this cap."""


@dataclass(frozen=True)
class TactileScales:
    """Normalisation of V's channels to [-1, 1].

    * channel 0-1 (shear direction): already unit length; (0, 0) when the shear is below
      ``min_shear`` of full scale.
    * channel 2 (shear magnitude): tangential load / full scale, clipped to [0, 1]. Full scale is
      ``shear_force_scale_n`` newtons per marker weight in simulation and ``shear_displacement_scale_px``
      pixels of marker displacement on the real sensor.
    * channel 3 (normal): local indentation / ``depth_scale_m``, clipped to [0, 1].
    """

    depth_scale_m: float = 0.003
    shear_force_scale_n: float = 3.0
    shear_displacement_scale_px: float = 12.0
    min_shear: float = 0.02

    def __post_init__(self) -> None:
        for k in ("depth_scale_m", "shear_force_scale_n", "shear_displacement_scale_px"):
            if getattr(self, k) <= 0:
                raise ValueError(f"TactileScales.{k} must be > 0, got {getattr(self, k)}")


@dataclass(frozen=True)
class MarkerLayout:
    """Marker geometry in the fingertip frame. Shapes: ``positions_m`` (33, 3), ``normals``,
    ``e1``, ``e2`` (33, 3) unit vectors, all in the fingertip frame; ``polar_rad`` and ``azimuth_rad``
    (33,) about the sensor axis ``axis`` (3,)."""

    positions_m: np.ndarray
    normals: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    polar_rad: np.ndarray
    azimuth_rad: np.ndarray
    radius_m: float
    axis: np.ndarray


@lru_cache(maxsize=8)
def marker_layout(radius_m: float = FINGERTIP_RADIUS_M) -> MarkerLayout:
    """The 33-marker layout on a cap of ``radius_m``."""
    polar, azim = [], []
    for ring, (p_deg, n) in enumerate(zip(RING_POLAR_DEG, RING_COUNTS, strict=True)):
        offset = 0.0 if ring % 2 else np.pi / max(n, 1)
        for k in range(n):
            polar.append(np.deg2rad(p_deg))
            azim.append(0.0 if n == 1 else offset + 2 * np.pi * k / n)
    polar_a, azim_a = np.array(polar), np.array(azim)
    n_vec = np.stack(
        [np.sin(polar_a) * np.cos(azim_a), np.sin(polar_a) * np.sin(azim_a), np.cos(polar_a)], axis=1
    )
    e1 = np.stack([-np.sin(azim_a), np.cos(azim_a), np.zeros_like(azim_a)], axis=1)
    e2 = np.cross(n_vec, e1)
    t = np.deg2rad(SENSOR_TILT_DEG)
    R_tilt = np.array([[np.cos(t), 0.0, np.sin(t)], [0.0, 1.0, 0.0], [-np.sin(t), 0.0, np.cos(t)]])
    n_vec, e1, e2 = n_vec @ R_tilt.T, e1 @ R_tilt.T, e2 @ R_tilt.T
    for arr in (n_vec, e1, e2):
        arr.setflags(write=False)
    return MarkerLayout(
        positions_m=radius_m * n_vec,
        normals=n_vec,
        e1=e1,
        e2=e2,
        polar_rad=polar_a,
        azimuth_rad=azim_a,
        radius_m=radius_m,
        axis=R_tilt @ np.array([0.0, 0.0, 1.0]),
    )


def encode_field(shear: np.ndarray, shear_full_scale: float, indentation_m: np.ndarray,
                 scales: TactileScales) -> np.ndarray:
    """Build V (33, 4) from raw per-marker quantities.

    ``shear`` (33, 2): tangential load per marker in its (e1, e2) basis, in the unit of
    ``shear_full_scale`` (N in simulation, px of marker displacement on the real sensor).
    ``indentation_m`` (33,): local indentation depth (m). Returns channels as documented in
    :class:`TactileScales`.
    """
    shear = np.asarray(shear, dtype=float).reshape(NUM_MARKERS, 2)
    mag = np.linalg.norm(shear, axis=1)
    mag_n = np.clip(mag / shear_full_scale, 0.0, 1.0)
    direction = np.zeros_like(shear)
    ok = mag_n >= scales.min_shear
    direction[ok] = shear[ok] / mag[ok, None]
    normal = np.clip(np.asarray(indentation_m, dtype=float).reshape(NUM_MARKERS) / scales.depth_scale_m, 0.0, 1.0)
    return np.concatenate([direction, mag_n[:, None], normal[:, None]], axis=1)

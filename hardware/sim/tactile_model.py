"""Simulated vision-based tactile fingertips: MuJoCo contacts -> the 33-marker field V and G.

For every contact on a fingertip's tactile geom (the elastomer), with penetration ``delta`` (eq. 4:
G ~ D_sensor = r - distance(P_TIP, surface), which is the contact's penetration because the cap is a
sphere of radius r about P_TIP) at direction ``u`` from the cap centre:

* **normal channel** - a flat indenter pressed ``delta`` into a sphere of radius r indents the surface
  at angle ``theta`` from ``u`` by ``max(0, delta - r (1 - cos theta))``: each marker gets that depth
  (the deepest over contacts) divided by ``TactileScales.depth_scale_m``;
* **shear** - the contact's tangential force on the fingertip, spread over the markers with a Gaussian
  in ``theta`` whose width is the contact patch's angular radius ``sqrt(2 r delta) / r`` plus
  ``base_spread_rad``, projected on each marker's tangent basis, over ``shear_force_scale_n``.

Noise (Gaussian on each normalised channel) and marker dropout are configurable and seeded.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..allegro import FINGERTIP_RADIUS_M, NUM_FINGERS
from ..tactile_layout import NUM_MARKERS, TactileScales, encode_field, marker_layout
from ..types import TactileReading


@dataclass(frozen=True)
class TactileModelConfig:
    scales: TactileScales = field(default_factory=TactileScales)
    base_spread_rad: float = 0.15
    """Angular spread (rad) of shear to neighbouring markers beyond the contact patch."""
    noise_std: float = 0.0
    """Std of Gaussian noise added to each normalised channel of V."""
    depth_noise_m: float = 0.0
    """Std of Gaussian noise on the reported indentation G (m)."""
    marker_dropout_prob: float = 0.0
    """Probability that a marker is reported invalid (occluded/untracked) in a frame."""
    contact_threshold_m: float = 1e-4
    """Minimum indentation (m) for a finger to report contact."""


@dataclass
class _Raw:
    indentation_m: np.ndarray  # (33,)
    shear_n: np.ndarray  # (33, 2)
    depth_m: float
    normal_force_n: float
    contact_point: np.ndarray  # (3,)


class SimTactileModel:
    """Computes :class:`~hardware.types.TactileReading` for the four fingertips of a :class:`SimWorld`."""

    def __init__(self, world, config: TactileModelConfig | None = None, rng: np.random.Generator | None = None):
        self.world = world
        self.config = config or TactileModelConfig()
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.layout = marker_layout(FINGERTIP_RADIUS_M)
        self._baseline = [None] * NUM_FINGERS

    def raw(self) -> list[_Raw]:
        """Per-finger unnormalised quantities from the current contacts."""
        w = self.world
        r = self.layout.radius_m
        tip_pos = w.tip_positions()
        tip_R = w.tip_frames()
        out = [_Raw(np.zeros(NUM_MARKERS), np.zeros((NUM_MARKERS, 2)), 0.0, 0.0, np.full(3, np.nan))
               for _ in range(NUM_FINGERS)]
        tip_of_geom = {int(g): f for f, g in enumerate(w.tip_geom_ids)}
        for c in w.contacts():
            for g, sign in ((c.geom1, -1.0), (c.geom2, 1.0)):
                f = tip_of_geom.get(g)
                if f is None:
                    continue
                delta = max(0.0, -c.dist_m)
                R = tip_R[f]
                p_loc = R.T @ (c.pos - tip_pos[f])
                n_p = np.linalg.norm(p_loc)
                if n_p < 1e-9:
                    continue
                u = p_loc / n_p
                F_loc = R.T @ (sign * c.force_world)  # force the object exerts on the fingertip
                cos_t = np.clip(self.layout.normals @ u, -1.0, 1.0)
                theta = np.arccos(cos_t)
                ind = np.maximum(0.0, delta - r * (1.0 - cos_t))
                raw = out[f]
                raw.indentation_m = np.maximum(raw.indentation_m, ind)
                F_t = F_loc - (F_loc @ u) * u
                sigma = np.sqrt(2.0 * r * delta) / r + self.config.base_spread_rad
                wgt = np.exp(-0.5 * (theta / sigma) ** 2)
                raw.shear_n += wgt[:, None] * np.stack([self.layout.e1 @ F_t, self.layout.e2 @ F_t], axis=1)
                raw.normal_force_n += max(0.0, -(F_loc @ u))
                if delta >= raw.depth_m:
                    raw.depth_m = delta
                    raw.contact_point = u * r
        return out

    def reset_reference(self) -> None:
        """Record the current state as the zero (subtracted from later readings)."""
        self._baseline = self.raw()

    def readings(self) -> tuple[TactileReading, ...]:
        cfg = self.config
        result = []
        for f, raw in enumerate(self.raw()):
            base = self._baseline[f]
            ind, shear, depth = raw.indentation_m, raw.shear_n, raw.depth_m
            if base is not None:
                ind = np.maximum(0.0, ind - base.indentation_m)
                shear = shear - base.shear_n
                depth = max(0.0, depth - base.depth_m)
            V = encode_field(shear, cfg.scales.shear_force_scale_n, ind, cfg.scales)
            if cfg.noise_std > 0:
                V = V + self.rng.normal(0.0, cfg.noise_std, V.shape)
                V[:, :2] = np.clip(V[:, :2], -1.0, 1.0)
                V[:, 2:] = np.clip(V[:, 2:], 0.0, 1.0)
            if cfg.depth_noise_m > 0:
                depth = max(0.0, depth + float(self.rng.normal(0.0, cfg.depth_noise_m)))
            valid = np.ones(NUM_MARKERS, dtype=bool)
            if cfg.marker_dropout_prob > 0:
                valid = self.rng.random(NUM_MARKERS) >= cfg.marker_dropout_prob
                V[~valid] = 0.0
            in_contact = depth >= cfg.contact_threshold_m
            result.append(TactileReading(
                field=V, depth_m=float(depth), normal_force_n=float(raw.normal_force_n), in_contact=bool(in_contact),
                contact_point=raw.contact_point if in_contact else np.full(3, np.nan), marker_valid=valid,
            ))
        return tuple(result)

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

**What the camera sees.** The elastomer covers the cap only out to ``gel_polar_max_rad`` about the
sensor axis (``GEL_POLAR_MAX_DEG``, the rigid shell beyond it); a real sensor's indentation G is the peak
of its depth image over that gel (:mod:`hardware.tactile_vision.processor`). So the reported ``depth_m``
is, per contact, the indentation the gel shows: ``delta`` where the contact lies on the gel, else what
reaches the gel's edge, ``max(0, delta - r (1 - cos(theta_c - theta_gel)))`` for a contact ``theta_c``
from the axis; ``in_contact``, ``contact_point`` (on the gel, at its edge for a contact beyond it) and
``normal_force_n`` (contacts the gel shows at all) follow from that. Before this limit, a fingertip
pushing with the side of its cap reported 1-2 mm that no real sensor could measure (9-38 % of the
in-contact finger-chunks per object in closed loop); ``gel_polar_max_rad = inf`` restores that. The field's
markers (all on the gel) are computed as before; the shear of a contact on the shell still reaches the
outer markers through its spread (an approximation kept so that recorded fields stay comparable).

Noise (Gaussian on each normalised channel) and marker dropout are configurable and seeded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..allegro import FINGERTIP_RADIUS_M, NUM_FINGERS
from ..tactile_layout import GEL_POLAR_MAX_DEG, NUM_MARKERS, TactileScales, encode_field, marker_layout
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
    gel_polar_max_rad: float = float(np.deg2rad(GEL_POLAR_MAX_DEG))
    """Polar angle (rad, about the sensor axis) out to which the sensor sees indentation (the gel's edge);
    inf: the whole cap, as if the shell were gel too."""

    def __post_init__(self) -> None:
        if not self.gel_polar_max_rad > 0:
            raise ValueError(f"TactileModelConfig.gel_polar_max_rad must be > 0 rad, got {self.gel_polar_max_rad}")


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
                shown_m, where = self._seen(u, delta)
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
                if shown_m <= 0.0 < delta:  # beyond the gel, and none of it reaches the gel
                    continue
                raw.normal_force_n += max(0.0, -(F_loc @ u))
                if shown_m >= raw.depth_m:
                    raw.depth_m = shown_m
                    raw.contact_point = where * r
        return out

    def _seen(self, u: np.ndarray, delta_m: float) -> tuple[float, np.ndarray]:
        """What the gel shows of a contact at unit direction ``u`` (3,) (fingertip frame) pressed
        ``delta_m`` deep: (indentation (m), unit direction (3,) of where it shows)."""
        axis = self.layout.axis
        cos_c = float(np.clip(u @ axis, -1.0, 1.0))
        beyond = math.acos(cos_c) - self.config.gel_polar_max_rad
        if beyond <= 0.0:
            return delta_m, u
        side = u - cos_c * axis
        n = float(np.linalg.norm(side))
        if n < 1e-12:  # opposite the axis: every direction of the edge is as near
            side = np.cross(axis, [1.0, 0.0, 0.0])
            n = float(np.linalg.norm(side))
        side = side / n
        g = self.config.gel_polar_max_rad
        edge = math.cos(g) * axis + math.sin(g) * side
        return max(0.0, delta_m - self.layout.radius_m * (1.0 - math.cos(beyond))), edge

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

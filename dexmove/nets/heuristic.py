"""Force planners: the source of the planned forces ``G_{1:T_f}`` the DexMove-Policy is conditioned on.

:class:`TafoForcePlanner` wraps a trained TaFo-Net. :class:`HeuristicForcePlanner` is the ablation
"w Heuristic Force" (paper Sec. 5.2, after Lin et al. 2025): each finger holds its current indentation,
and if slip is detected it is raised by a fixed increment.

**Slip** on a finger in contact at the current frame: the mean shear magnitude over its 33 markers
(V channel 2, fraction of full scale) rose by more than ``slip_rise`` since the previous frame, or exceeds
``slip_level`` (the pad is near its tangential limit).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .tafonet import TaFoNet

SHEAR_MAG_CHANNEL = 2


class ForcePlanner(Protocol):
    """Plans G_{1:T_f} (B, T_f, F) in metres of indentation from the T_p most recent frames."""

    def plan(self, tactile: np.ndarray, obj_pose: np.ndarray, target: np.ndarray, force: np.ndarray,
             in_contact: np.ndarray) -> np.ndarray:
        """``tactile`` (B, T_p, F, 33, 4), ``obj_pose`` (B, T_p, 3), ``target`` (B, 3), ``force`` (B, T_p, F)
        m, ``in_contact`` (B, T_p, F) bool (a missing batch axis is added)."""
        ...


@dataclass(frozen=True)
class HeuristicForceConfig:
    t_f: int = 5
    increment_m: float = 0.0002
    """indentation added to a slipping finger's plan (m; 0.2 mm is about +1.5 N on the fingertip pad)"""
    slip_rise: float = 0.05
    """rise of the mean shear magnitude (fraction of full scale) per frame that counts as slip"""
    slip_level: float = 0.6
    """mean shear magnitude (fraction of full scale) that counts as slip"""
    max_depth_m: float = 0.003
    """the plan never exceeds this indentation (the sensor's full scale)"""

    def __post_init__(self) -> None:
        if self.t_f < 1 or self.increment_m < 0 or self.max_depth_m <= 0:
            raise ValueError(f"invalid HeuristicForceConfig {self}: need t_f >= 1, increment_m >= 0, max_depth_m > 0")


class HeuristicForcePlanner:
    """Hold the current force; raise it by ``increment_m`` on the fingers that slip."""

    def __init__(self, cfg: HeuristicForceConfig = HeuristicForceConfig()):
        self.cfg = cfg

    def slip(self, tactile: np.ndarray, in_contact: np.ndarray) -> np.ndarray:
        """(B, F) bool: slip at the current frame (see the module docstring)."""
        mag = np.asarray(tactile, dtype=np.float32)[..., SHEAR_MAG_CHANNEL].mean(axis=-1)  # (B, T_p, F)
        rise = mag[:, -1] - mag[:, -2] if mag.shape[1] > 1 else np.zeros_like(mag[:, -1])
        return np.asarray(in_contact, dtype=bool)[:, -1] & ((rise > self.cfg.slip_rise) | (mag[:, -1] > self.cfg.slip_level))

    def plan(self, tactile, obj_pose, target, force, in_contact) -> np.ndarray:
        tactile, force, in_contact = _batched(tactile, 5), _batched(force, 3), _batched(in_contact, 3)
        g0 = force[:, -1].astype(np.float32)
        g = g0 + self.cfg.increment_m * self.slip(tactile, in_contact)
        g = np.clip(g, 0.0, self.cfg.max_depth_m)
        return np.repeat(g[:, None], self.cfg.t_f, axis=1)


class TafoForcePlanner:
    """G_{1:T_f} from a TaFo-Net's predicted fields (:func:`~.tafonet.force_from_field`)."""

    def __init__(self, net: TaFoNet):
        self.net = net.eval()

    def plan(self, tactile, obj_pose, target, force=None, in_contact=None) -> np.ndarray:
        return self.net.predict(tactile, obj_pose, target)["force"]


def _batched(x, dims: int) -> np.ndarray:
    a = np.asarray(x)
    return a[None] if a.ndim == dims - 1 else a

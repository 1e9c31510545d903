"""Keep commanded finger postures apart: a self-collision filter on A_hand.

The paper's success rule fails a trial on any self-collision. Adjacent fingers of the Allegro hand
(index-middle, middle-ring, and the thumb against them) touch when a posture abducts them towards each
other while they flex differently - a contact candidate can ask for that, and so can a motion policy
during the push. :class:`SelfCollisionGuard` measures the distance between every pair of link geoms of
different fingers in the hand model (:mod:`.kinematics`, ``mujoco.mj_geomDistance``; the
wrist pose does not matter) and, when a commanded posture brings a pair closer than ``margin_m``, moves
the abduction joints (``*_j0``, the thumb's ``th_j0``/``th_j1``) of the two fingers apart along the
finite-difference gradient of their distance, within the joint limits, until the pair is clear or
``max_change_rad`` is used up. Flexion is never changed, so the fingertips stay in their plane of
motion. :class:`skills.dexmove.MoveObjectToPose` passes every hand command through it.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import mujoco
import numpy as np

from hardware import allegro

from .kinematics import kinematic_hand

_FINGER_OF_PREFIX = {"ff": 0, "mf": 1, "rf": 2, "th": 3}


@dataclass(frozen=True)
class SelfCollisionConfig:
    margin_m: float = 0.003
    """Smallest distance kept between links of different fingers (m)."""
    step_rad: float = 0.03
    """Largest change of one abduction joint per iteration (rad)."""
    max_change_rad: float = 0.3
    """Largest total change of one abduction joint from the requested posture (rad)."""
    iterations: int = 12


class SelfCollisionGuard:
    """``filter(a_hand)`` -> a posture whose fingers keep ``margin_m`` apart (or as far as it could get)."""

    def __init__(self, config: SelfCollisionConfig | None = None):
        self.config = config or SelfCollisionConfig()
        self.hand = kinematic_hand()
        m = self.hand.model
        finger_geoms: list[tuple[int, int]] = []
        for g in range(m.ngeom):
            prefix = m.geom(g).name.split("_", 1)[0]
            if prefix in _FINGER_OF_PREFIX and not m.geom(g).name.endswith("_base_geom"):
                finger_geoms.append((g, _FINGER_OF_PREFIX[prefix]))
        self.pairs = np.array([(a, b, fa, fb) for i, (a, fa) in enumerate(finger_geoms)
                               for b, fb in finger_geoms[i + 1:] if fa != fb])
        self._fromto = np.zeros(6)
        self._q = np.zeros(23)
        self._q[3] = 1.0  # identity wrist: only relative finger geometry matters

    def distances(self, a_hand: np.ndarray) -> np.ndarray:
        """(P,) distance (m, negative when overlapping, capped at 5 cm) of every pair of different fingers'
        links at posture ``a_hand`` (16,) rad."""
        self._pose(a_hand)
        return np.array([self._distance(k) for k in range(len(self.pairs))])

    def pair_distance(self, a_hand: np.ndarray, k: int) -> float:
        """Distance (m) of pair ``k`` alone at posture ``a_hand``."""
        self._pose(a_hand)
        return self._distance(k)

    def _pose(self, a_hand: np.ndarray) -> None:
        self._q[7:] = a_hand
        self.hand.forward(self._q)  # the hand model may be shared: always posed before it is read

    def _distance(self, k: int) -> float:
        a, b = int(self.pairs[k, 0]), int(self.pairs[k, 1])
        return mujoco.mj_geomDistance(self.hand.model, self.hand.data, a, b, 0.05, self._fromto)

    def clearance(self, a_hand: np.ndarray) -> float:
        """Smallest distance between links of different fingers (m)."""
        return float(self.distances(np.asarray(a_hand, float)).min())

    def filter(self, a_hand: np.ndarray, margin_m: float | None = None) -> np.ndarray:
        """``a_hand`` (16,) rad with the abduction joints of fingers closer than ``margin_m`` (default: the
        config's) moved apart."""
        c = self.config
        margin = c.margin_m if margin_m is None else float(margin_m)
        req = np.asarray(a_hand, float)
        q = req.copy()
        dist = self.distances(q)
        for _ in range(c.iterations):
            worst = int(np.argmin(dist))
            if dist[worst] >= margin:
                break
            _, _, fa, fb = self.pairs[worst]
            joints = list(allegro.ABDUCTION_JOINTS[fa] + allegro.ABDUCTION_JOINTS[fb])
            grad = np.zeros(16)
            h = 0.01
            for j in joints:
                qp = q.copy()
                qp[j] = min(qp[j] + h, allegro.JOINT_UPPER_RAD[j])
                qm = q.copy()
                qm[j] = max(qm[j] - h, allegro.JOINT_LOWER_RAD[j])
                if qp[j] > qm[j]:
                    grad[j] = (self.pair_distance(qp, worst) - self.pair_distance(qm, worst)) / (qp[j] - qm[j])
            norm = float(np.abs(grad).max())
            if norm < 1e-6:
                break
            q = q + grad / norm * c.step_rad
            q = np.clip(q, req - c.max_change_rad, req + c.max_change_rad)
            q = np.clip(q, allegro.JOINT_LOWER_RAD, allegro.JOINT_UPPER_RAD)
            dist = self.distances(q)
        return q


@lru_cache(maxsize=1)
def self_collision_guard() -> SelfCollisionGuard:
    """One hand model per process."""
    return SelfCollisionGuard()


__all__ = ["SelfCollisionConfig", "SelfCollisionGuard", "self_collision_guard"]

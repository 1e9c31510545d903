"""The two guards on the hand's commands that keep the fingers apart (paper Sec. 5.1 fails any self-collision).

* the **filter** - every commanded posture (contact and push) keeps links of different fingers
  ``self_collision_margin_m`` apart by moving their abduction joints apart
  (:class:`dexmove.hand_model.SelfCollisionGuard`);
* the **reflex** - contact with the object or the table deflects fingers sideways, past what the filter
  keeps clear on the commands: when the *measured* posture brings two fingers closer than
  ``self_collision_reflex_m``, the abduction joints get an offset (to the margin in the measured posture)
  that stays for the rest of the push segment.
"""

from __future__ import annotations

import numpy as np

from dexmove.hand_model import self_collision_guard

__all__ = ["REFLEX_MAX_RAD", "HandSafety"]

REFLEX_MAX_RAD = 0.3
"""Largest offset the reflex adds to one abduction joint (rad)."""


class HandSafety:
    """The self-collision filter and reflex with margins in metres; a margin of 0 switches a guard off
    (the reflex needs the filter's margin too)."""

    def __init__(self, margin_m: float, reflex_m: float):
        self.margin_m, self.reflex_m = float(margin_m), float(reflex_m)

    def filter(self, a_hand: np.ndarray) -> np.ndarray:
        """``a_hand`` (16,) rad through the self-collision filter (unless it is off)."""
        if self.margin_m <= 0:
            return np.asarray(a_hand, float)
        return self_collision_guard().filter(a_hand, self.margin_m)

    def reflex(self, measured_rad: np.ndarray, offset_rad: np.ndarray) -> np.ndarray:
        """The abduction offset (16,) rad after seeing the measured posture ``measured_rad`` (16,)."""
        if self.reflex_m <= 0 or self.margin_m <= 0:
            return offset_rad
        guard = self_collision_guard()
        q = np.asarray(measured_rad, float)
        if guard.clearance(q) >= self.reflex_m:
            return offset_rad
        apart = guard.filter(q, self.margin_m) - q  # only abduction joints change
        return np.clip(offset_rad + apart, -REFLEX_MAX_RAD, REFLEX_MAX_RAD)

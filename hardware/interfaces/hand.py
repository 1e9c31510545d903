"""The hand: 16 joint position targets and measured positions, real Allegro order.

Order: index j0-j3, middle j0-j3, ring j0-j3, thumb j0-j3, base to tip (see :mod:`hardware.allegro`).
Targets are clipped to the joint limits; the clipped vector is returned. A joint-space PD loop on the
device (hardware PD thread or MuJoCo position actuators) tracks them.
"""

from __future__ import annotations

import abc

import numpy as np

from .. import allegro
from ..errors import SafetyError
from ..types import HandState
from .base import Actuator


class Hand(Actuator):
    joint_names: tuple[str, ...] = allegro.JOINT_NAMES
    finger_names: tuple[str, ...] = allegro.FINGERS

    def __init__(
        self,
        name: str,
        lower_rad: np.ndarray = allegro.JOINT_LOWER_RAD,
        upper_rad: np.ndarray = allegro.JOINT_UPPER_RAD,
        max_speed_rad_s: float = allegro.MAX_JOINT_SPEED_RAD_S,
    ):
        super().__init__(name)
        self.lower_rad = np.asarray(lower_rad, dtype=float).copy()
        self.upper_rad = np.asarray(upper_rad, dtype=float).copy()
        self.max_speed_rad_s = float(max_speed_rad_s)

    @property
    def num_joints(self) -> int:
        return len(self.joint_names)

    def command_positions(self, targets_rad: np.ndarray) -> np.ndarray:
        """Set joint position targets (16,) rad. Returns the clipped targets actually applied.

        Raises :class:`SafetyError` (nothing moves) on a wrong shape, non-finite values or when stopped.
        """
        self.require_ready()
        q = np.asarray(targets_rad, dtype=float)
        who = f"{type(self).__name__} {self.name!r}"
        if q.shape != (self.num_joints,):
            raise SafetyError(f"{who}: expected {self.num_joints} joint targets, got shape {q.shape}; command rejected")
        if not np.all(np.isfinite(q)):
            bad = [self.joint_names[i] for i in np.flatnonzero(~np.isfinite(q))]
            raise SafetyError(f"{who}: non-finite targets for {bad}; command rejected")
        applied = np.clip(q, self.lower_rad, self.upper_rad)
        self._command(applied)
        return applied

    @abc.abstractmethod
    def _command(self, targets_rad: np.ndarray) -> None:
        """Device-specific: track validated, clipped targets."""

    @abc.abstractmethod
    def read_state(self) -> HandState:
        """Measured joint positions (16,) rad, timestamped."""

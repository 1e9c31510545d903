"""Object pose tracking (ArUco on hardware, simulator state with noise in sim)."""

from __future__ import annotations

import abc

import numpy as np

from ..types import TrackerFrame
from .base import Sensor


class ObjectTracker(Sensor):
    """Poses of the known objects. A lost object keeps its last pose with ``lost=True``."""

    @property
    @abc.abstractmethod
    def object_names(self) -> tuple[str, ...]: ...

    @abc.abstractmethod
    def read(self) -> TrackerFrame:
        """Newest poses of every tracked object."""

    @property
    def viewpoints_m(self) -> np.ndarray:
        """(K, 3) positions (table frame, m) the tracker sees the objects from - its cameras - so that a skill
        can move the hand out of their lines of sight; (0, 3) when it has none to offer."""
        return np.zeros((0, 3))

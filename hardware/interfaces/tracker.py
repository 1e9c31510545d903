"""Object pose tracking (ArUco on hardware, simulator state with noise in sim)."""

from __future__ import annotations

import abc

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

"""RGB-D cameras with intrinsics and their pose in the table frame."""

from __future__ import annotations

import abc

import numpy as np

from ..geometry import Pose3D
from ..types import CameraIntrinsics, DepthFrame
from .base import Sensor


class DepthCamera(Sensor):
    """An RGB-D camera. ``camera_pose`` is T_table_camera in the OpenCV optical convention."""

    @property
    @abc.abstractmethod
    def intrinsics(self) -> CameraIntrinsics: ...

    @property
    @abc.abstractmethod
    def camera_pose(self) -> Pose3D: ...

    @property
    def has_segmentation(self) -> bool:
        """Whether :meth:`capture` fills ``DepthFrame.segmentation``."""
        return False

    @abc.abstractmethod
    def capture(self) -> DepthFrame:
        """One aligned colour + depth (+ segmentation) frame."""

    def capture_color(self) -> np.ndarray:
        """Colour only, (H, W, 3) uint8 RGB; devices override it when that is cheaper than :meth:`capture`."""
        return self.capture().color

"""RGB-D cameras with intrinsics and their pose in the table frame."""

from __future__ import annotations

import abc

import numpy as np

from ..geometry import Pose3D
from ..types import CameraIntrinsics, DepthFrame, PixelBox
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

    def capture_geometry(self, roi: PixelBox | None = None) -> DepthFrame:
        """A frame for geometry (depth, segmentation, pose) where ``roi`` is all that is needed: devices that
        can skip the colour image, or read only ``roi``, override this and leave ``color`` all zero and the
        pixels outside ``roi`` invalid (depth 0, segmentation 0); the default is :meth:`capture`."""
        return self.capture()

    def capture_color(self) -> np.ndarray:
        """Colour only, (H, W, 3) uint8 RGB; devices override it when that is cheaper than :meth:`capture`."""
        return self.capture().color

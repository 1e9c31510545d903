"""Calibration helpers for the real rig: camera extrinsics from a ChArUco board, hand joint zero offsets.

Their results are files the hardware configuration points at (``extrinsics_file``, ``zero_offsets_file``).
"""

from .charuco import (
           BoardPose,
           CharucoBoardSpec,
           board_image,
           camera_extrinsics,
           estimate_board_pose,
           write_extrinsics,
)
from .hand_zero import measure_zero_offsets, write_zero_offsets, zero_offsets_from_samples

__all__ = ["BoardPose", "CharucoBoardSpec", "board_image", "camera_extrinsics", "estimate_board_pose",
           "measure_zero_offsets", "write_extrinsics", "write_zero_offsets", "zero_offsets_from_samples"]

"""Validation of raw tactile camera frames: every processing entry point checks its input here."""

from __future__ import annotations

import numpy as np

from ..errors import DeviceError


class BadFrameError(DeviceError):
    """A tactile camera frame is unusable (empty, wrong size, wrong dtype or channel count)."""


def check_frame(frame: object, width_px: int, height_px: int, where: str = "tactile frame") -> np.ndarray:
    """``frame`` as a contiguous (height, width) uint8 grayscale image, or :class:`BadFrameError`.

    Accepts (H, W) uint8, or (H, W, 3) / (H, W, 1) uint8 from a decoder that returns BGR for the
    sensor's single-channel MJPG (the channels are equal; the first one is used).
    """
    if frame is None:
        raise BadFrameError(f"{where}: no image (None); the camera returned nothing")
    if not isinstance(frame, np.ndarray):
        raise BadFrameError(f"{where}: expected a numpy array, got {type(frame).__name__}")
    if frame.size == 0:
        raise BadFrameError(f"{where}: empty image (shape {frame.shape})")
    if frame.dtype != np.uint8:
        raise BadFrameError(f"{where}: dtype {frame.dtype}, expected uint8 (8-bit grayscale)")
    if frame.ndim == 3 and frame.shape[2] in (1, 3):
        frame = frame[:, :, 0]
    elif frame.ndim != 2:
        raise BadFrameError(f"{where}: shape {frame.shape}, expected ({height_px}, {width_px}) grayscale "
                            f"or ({height_px}, {width_px}, 3)")
    if frame.shape != (height_px, width_px):
        raise BadFrameError(f"{where}: image is {frame.shape[1]}x{frame.shape[0]} px, expected "
                            f"{width_px}x{height_px} (width x height)")
    return np.ascontiguousarray(frame)

"""A stand-in for ``pyrealsense2``: the names RealSenseCamera uses, serving given images.

``make_pyrealsense2({serial: source})`` where ``source()`` returns ``(color (H, W, 3) uint8, depth (H, W)
uint16 counts)`` already aligned to colour; ``intrinsics`` per serial sets fx, fy, ppx, ppy. ``align.process``
marks the frame set as aligned (a real align reprojects depth; the stand-in's depth is aligned by
construction). A serial listed in ``module.stalled`` makes ``wait_for_frames`` time out with RuntimeError,
as the real library does.
"""

from __future__ import annotations

import types
from collections.abc import Callable

import numpy as np


def make_pyrealsense2(sources: dict[str, Callable[[], tuple[np.ndarray, np.ndarray]]],
                      intrinsics: dict[str, tuple[float, float, float, float]] | None = None,
                      depth_scale: float = 0.001) -> types.ModuleType:
    rs = types.ModuleType("pyrealsense2")
    rs.stalled = set()
    rs.started = []
    intrinsics = intrinsics or {}
    rs.stream = types.SimpleNamespace(depth="depth", color="color")
    rs.format = types.SimpleNamespace(z16="z16", rgb8="rgb8", bgr8="bgr8")
    rs.camera_info = types.SimpleNamespace(serial_number="serial_number")

    class _Device:
        def __init__(self, serial):
            self.serial = serial

        def get_info(self, key):
            return self.serial

        def first_depth_sensor(self):
            return types.SimpleNamespace(get_depth_scale=lambda: depth_scale)

    class context:  # noqa: N801 - pyrealsense2's spelling
        def query_devices(self):
            return [_Device(s) for s in sources]

    class config:  # noqa: N801
        def __init__(self):
            self.serial, self.streams = None, {}

        def enable_device(self, serial):
            self.serial = serial

        def enable_stream(self, stream, width, height, fmt, fps):
            self.streams[stream] = (width, height, fmt, fps)

    class _Frame:
        def __init__(self, data):
            self._data = data

        def get_data(self):
            return self._data

        def __bool__(self):
            return self._data is not None

    class _FrameSet:
        def __init__(self, color, depth, aligned=False):
            self.color, self.depth, self.aligned = color, depth, aligned

        def get_color_frame(self):
            return _Frame(self.color)

        def get_depth_frame(self):
            return _Frame(self.depth if self.aligned else None)

    class align:  # noqa: N801
        def __init__(self, to_stream):
            if to_stream != rs.stream.color:
                raise ValueError("the stand-in aligns to colour only")

        def process(self, frames):
            return _FrameSet(frames.color, frames.depth, aligned=True)

    class pipeline:  # noqa: N801
        def __init__(self, ctx=None):
            self.cfg = None

        def start(self, cfg):
            if rs.format.rgb8 != cfg.streams[rs.stream.color][2]:
                raise RuntimeError("stand-in serves rgb8 colour only")
            self.cfg = cfg
            rs.started.append(cfg.serial)
            w, h = cfg.streams[rs.stream.color][:2]
            fx, fy, cx, cy = intrinsics.get(cfg.serial, (600.0, 600.0, (w - 1) / 2, (h - 1) / 2))
            intr = types.SimpleNamespace(width=w, height=h, fx=fx, fy=fy, ppx=cx, ppy=cy, coeffs=[0.0] * 5)
            stream = types.SimpleNamespace(as_video_stream_profile=lambda: types.SimpleNamespace(
                get_intrinsics=lambda: intr))
            return types.SimpleNamespace(get_device=lambda: _Device(cfg.serial), get_stream=lambda s: stream)

        def wait_for_frames(self, timeout_ms=5000):
            if self.cfg.serial in rs.stalled:
                raise RuntimeError(f"Frame didn't arrive within {timeout_ms}")
            color, depth = sources[self.cfg.serial]()
            return _FrameSet(color, depth)

        def stop(self):
            rs.started.remove(self.cfg.serial)

    for obj in (context, config, align, pipeline):
        setattr(rs, obj.__name__, obj)
    return rs

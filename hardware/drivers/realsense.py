"""Intel RealSense (D435i) RGB-D cameras through pyrealsense2 (``pip install 'dexmove[hardware]'``).

One :class:`RealSenseCamera` per camera, chosen by serial number (``rs.config.enable_device``), each with
its own pipeline streaming colour (RGB8) and depth (Z16) at the same size and rate. Depth is aligned to
the colour image (``rs.align(rs.stream.color)``), so both share the colour stream's intrinsics; depth
counts are scaled by the device's depth scale (0.001 m per unit on D4xx) to metres, 0 where invalid.
``camera_pose`` (T_table_camera, OpenCV optical frame) comes from the extrinsics calibration
(:mod:`hardware.calibration.charuco` writes it), not from the device.

A frame that does not arrive within ``frame_timeout_ms`` raises :class:`~hardware.errors.StaleSensorError`.
Time stamps are ``time.monotonic()`` at arrival (the device's own clock is not the host's).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from types import ModuleType

import numpy as np

from ..errors import DeviceError, StaleSensorError
from ..geometry import Pose3D
from ..interfaces import DepthCamera
from ..optional import require
from ..types import CameraIntrinsics, DepthFrame


@dataclass(frozen=True)
class RealSenseConfig:
    serial: str
    width: int = 640
    height: int = 480
    fps: int = 30
    camera_pose: Pose3D = field(default_factory=Pose3D.identity)
    """T_table_camera from the extrinsics calibration (OpenCV optical frame)."""
    frame_timeout_ms: int = 200
    stale_after_s: float = 0.2


def connected_serials(rs: ModuleType) -> list[str]:
    """Serial numbers of every RealSense device on the USB bus."""
    return [d.get_info(rs.camera_info.serial_number) for d in rs.context().query_devices()]


class RealSenseCamera(DepthCamera):
    """One RealSense camera by serial number (see the module docstring)."""

    def __init__(self, config: RealSenseConfig, name: str | None = None, module: ModuleType | None = None):
        super().__init__(name or f"realsense_{config.serial}", config.stale_after_s)
        self.config = config
        self._module = module
        self._rs: ModuleType | None = None
        self._pipe = None
        self._align = None
        self._depth_scale = 0.001
        self._intrinsics: CameraIntrinsics | None = None

    @property
    def intrinsics(self) -> CameraIntrinsics:
        if self._intrinsics is None:
            raise DeviceError(f"RealSense {self.name!r}: intrinsics are read from the device; connect() first")
        return self._intrinsics

    @property
    def camera_pose(self) -> Pose3D:
        return self.config.camera_pose

    @property
    def depth_scale_m(self) -> float:
        return self._depth_scale

    def _connect(self) -> None:
        rs = self._module or require("pyrealsense2", "the RealSense camera driver")
        self._rs = rs
        c = self.config
        serials = connected_serials(rs)
        if c.serial not in serials:
            raise DeviceError(f"RealSense {self.name!r}: no camera with serial {c.serial!r}; connected: "
                              f"{', '.join(serials) or 'none'} (check the USB 3 cable and `rs-enumerate-devices`)")
        cfg = rs.config()
        cfg.enable_device(c.serial)
        cfg.enable_stream(rs.stream.depth, c.width, c.height, rs.format.z16, c.fps)
        cfg.enable_stream(rs.stream.color, c.width, c.height, rs.format.rgb8, c.fps)
        pipe = rs.pipeline()
        try:
            profile = pipe.start(cfg)
        except RuntimeError as e:
            raise DeviceError(f"RealSense {self.name!r} ({c.serial}): cannot start {c.width}x{c.height} at "
                              f"{c.fps} fps ({e})") from e
        self._depth_scale = float(profile.get_device().first_depth_sensor().get_depth_scale())
        intr = profile.get_stream(rs.stream.color).as_video_stream_profile().get_intrinsics()
        self._intrinsics = CameraIntrinsics(int(intr.width), int(intr.height), float(intr.fx), float(intr.fy),
                                            float(intr.ppx), float(intr.ppy), tuple(float(v) for v in intr.coeffs))
        self._align = rs.align(rs.stream.color)
        self._pipe = pipe

    def _close(self) -> None:
        if self._pipe is not None:
            self._pipe.stop()
            self._pipe = None

    def _frames(self):
        try:
            frames = self._pipe.wait_for_frames(self.config.frame_timeout_ms)
        except RuntimeError as e:
            raise StaleSensorError(f"RealSense {self.name!r}: no frame within {self.config.frame_timeout_ms} ms "
                                   f"({e})") from e
        return time.monotonic(), self._align.process(frames)

    def capture(self) -> DepthFrame:
        self.require_connected()
        stamp, fs = self._frames()
        depth_f, color_f = fs.get_depth_frame(), fs.get_color_frame()
        if not depth_f or not color_f:
            raise StaleSensorError(f"RealSense {self.name!r}: incomplete frame set (depth or colour missing)")
        depth = np.asanyarray(depth_f.get_data()).astype(np.float32) * self._depth_scale
        color = np.asanyarray(color_f.get_data()).copy()
        k = self.intrinsics
        if color.shape != (k.height, k.width, 3) or depth.shape != (k.height, k.width):
            raise DeviceError(f"RealSense {self.name!r}: frame shapes {color.shape} / {depth.shape} do not match "
                              f"the {k.width}x{k.height} stream")
        self.check_fresh(stamp, time.monotonic())
        return DepthFrame(stamp, color, depth, k, self.camera_pose)

    def capture_color(self) -> np.ndarray:
        self.require_connected()
        _, fs = self._frames()
        return np.asanyarray(fs.get_color_frame().get_data()).copy()

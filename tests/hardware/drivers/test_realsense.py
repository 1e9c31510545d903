"""The RealSense driver against the pyrealsense2 stand-in."""

from __future__ import annotations

import numpy as np
import pytest

from hardware.drivers.realsense import RealSenseCamera, RealSenseConfig
from hardware.drivers.standins.realsense import make_pyrealsense2
from hardware.errors import DeviceError, StaleSensorError
from hardware.geometry import Pose3D

H, W = 48, 64


def source(value: int, depth_counts: int):
    def make():
        color = np.full((H, W, 3), value, np.uint8)
        depth = np.full((H, W), depth_counts, np.uint16)
        depth[0, 0] = 0  # an invalid pixel
        return color, depth
    return make


@pytest.fixture
def rs():
    return make_pyrealsense2({"111": source(10, 800), "222": source(200, 1500)},
                             intrinsics={"111": (50.0, 51.0, 31.5, 23.5)})


def test_several_cameras_by_serial_with_aligned_depth_in_metres(rs):
    pose = Pose3D(np.array([0.1, 0.2, 0.9]), np.array([0.0, 1.0, 0.0, 0.0]))
    a = RealSenseCamera(RealSenseConfig("111", W, H, camera_pose=pose), name="left", module=rs)
    b = RealSenseCamera(RealSenseConfig("222", W, H), name="right", module=rs)
    with a, b:
        assert sorted(rs.started) == ["111", "222"]
        fa, fb = a.capture(), b.capture()
        assert fa.color.shape == (H, W, 3) and fa.color[0, 0, 0] == 10 and fb.color[0, 0, 0] == 200
        assert fa.depth_m.dtype == np.float32 and fa.depth_m[5, 5] == pytest.approx(0.8) and fa.depth_m[0, 0] == 0
        assert fb.depth_m[5, 5] == pytest.approx(1.5)
        k = a.intrinsics
        assert (k.fx, k.fy, k.cx, k.cy, k.width, k.height) == (50.0, 51.0, 31.5, 23.5, W, H)
        assert fa.camera_pose == pose and a.camera_pose == pose
        # the point cloud uses the intrinsics and the extrinsics: the centre pixel lies 0.8 m below the camera
        pt = fa.deproject(np.array([31.5]), np.array([23.5]))[0]
        assert np.allclose(pt, [0.1, 0.2, 0.1], atol=1e-6)
        assert a.capture_color()[0, 0, 0] == 10
    assert rs.started == []


def test_unknown_serial_lists_the_connected_cameras(rs):
    with pytest.raises(DeviceError, match="no camera with serial '999'; connected: 111, 222"):
        RealSenseCamera(RealSenseConfig("999"), module=rs).connect()


def test_frame_timeout_is_stale(rs):
    cam = RealSenseCamera(RealSenseConfig("111", W, H), module=rs)
    with cam:
        rs.stalled.add("111")
        with pytest.raises(StaleSensorError, match="no frame within 200 ms"):
            cam.capture()


def test_intrinsics_need_a_connection(rs):
    with pytest.raises(DeviceError, match="connect"):
        _ = RealSenseCamera(RealSenseConfig("111"), module=rs).intrinsics

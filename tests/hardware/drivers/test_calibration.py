"""Calibration helpers: camera extrinsics from a synthetic ChArUco image, hand zero offsets on the firmware sim."""

from __future__ import annotations

import time
import uuid

import cv2
import numpy as np
import pytest

from hardware import allegro
from hardware.calibration import (
    CharucoBoardSpec,
    board_image,
    camera_extrinsics,
    estimate_board_pose,
    measure_zero_offsets,
    write_extrinsics,
    write_zero_offsets,
    zero_offsets_from_samples,
)
from hardware.drivers.allegro_can import AllegroCanConfig, AllegroCanHand
from hardware.drivers.allegro_firmware_sim import AllegroFirmwareSim, FirmwareSimConfig
from hardware.drivers.build import read_zero_offsets
from hardware.drivers.config import read_pose_file
from hardware.errors import DeviceError
from hardware.geometry import Pose3D, axis_angle_to_quat, quat_mul
from hardware.types import CameraIntrinsics

K = CameraIntrinsics(640, 480, 600.0, 600.0, 319.5, 239.5)
SPEC = CharucoBoardSpec()
PX_PER_M = 4000.0


def render_board(T_camera_board: Pose3D) -> np.ndarray:
    """The board seen by a pinhole camera K at T_camera_board (a homography of the printed image)."""
    img = board_image(SPEC, PX_PER_M)
    R, t = T_camera_board.rotation, T_camera_board.position
    H = K.K @ np.column_stack([R[:, 0], R[:, 1], t]) @ np.diag([1 / PX_PER_M, 1 / PX_PER_M, 1.0])
    out = cv2.warpPerspective(img, H, (K.width, K.height), flags=cv2.INTER_AREA, borderValue=255)
    return cv2.GaussianBlur(out, (3, 3), 0.6)


def test_board_pose_from_a_synthetic_image():
    true = Pose3D(np.array([-0.12, -0.08, 0.55]), axis_angle_to_quat([0.25, -0.15, 0.1]))
    est = estimate_board_pose(render_board(true), K, SPEC)
    assert est.corners >= 20 and est.reprojection_px < 0.5
    assert np.linalg.norm(est.camera_from_board.position - true.position) < 0.002
    assert np.degrees(est.camera_from_board.rotation_angle_to(true)) < 0.3


def test_camera_extrinsics_written_and_read_back(tmp_path):
    # face up on the table: the board's z (into the board) points down
    board_in_table = Pose3D(np.array([-0.05, 0.1, 0.0]), quat_mul(axis_angle_to_quat([0.0, 0.0, 0.3]),
                                                                   axis_angle_to_quat([np.pi, 0.0, 0.0])))
    centre = board_in_table.transform_points(np.array([[0.14, 0.10, 0.0]]))[0]
    cam_in_table = Pose3D(centre + [0.0, 0.2, 0.6], axis_angle_to_quat([np.pi - 0.2, 0.1, 0.0]))
    T_camera_board = cam_in_table.inverse().compose(board_in_table)
    pose, poses = camera_extrinsics([render_board(T_camera_board)] * 2, K, SPEC, board_in_table)
    assert np.linalg.norm(pose.position - cam_in_table.position) < 0.003
    assert np.degrees(pose.rotation_angle_to(cam_in_table)) < 0.3
    path = write_extrinsics(tmp_path / "elbow.yaml", "elbow", "123", pose, poses)
    assert read_pose_file(path, "T_table_camera") == pose


def test_no_board_is_a_clear_error():
    with pytest.raises(DeviceError, match="ChArUco board not found: 0 corners detected, need 10"):
        estimate_board_pose(np.full((480, 640), 255, np.uint8), K, SPEC)


def test_zero_offsets_from_samples_refuses_motion():
    ref = allegro.ZERO_POSE_RAD
    bias = np.linspace(-0.05, 0.05, 16)
    rng = np.random.default_rng(0)
    samples = ref + bias + rng.normal(0, 1e-4, (50, 16))
    assert np.allclose(zero_offsets_from_samples(samples, ref), bias, atol=1e-4)
    samples[10:, 6] += 0.1
    with pytest.raises(DeviceError, match="mf_j2"):
        zero_offsets_from_samples(samples, ref)


def test_measure_zero_offsets_on_the_firmware_sim(tmp_path):
    channel = f"zero-{uuid.uuid4().hex[:8]}"
    bias = np.radians(np.linspace(-3, 3, 16))
    start = allegro.ZERO_POSE_RAD + bias
    with AllegroFirmwareSim(channel, FirmwareSimConfig(initial_positions_rad=tuple(start))) as sim:
        with AllegroCanHand(AllegroCanConfig(interface="virtual", channel=channel)) as hand:
            offsets = measure_zero_offsets(hand, duration_s=0.15)
        assert np.allclose(offsets, bias, atol=0.003)
        path = write_zero_offsets(tmp_path / "hand_zero.yaml", offsets)
        loaded = read_zero_offsets(path)
        cfg = AllegroCanConfig(interface="virtual", channel=channel, zero_offsets_rad=tuple(loaded))
        with AllegroCanHand(cfg) as hand:
            time.sleep(0.02)
            q, raw = hand.read_state().positions_rad, sim.positions_rad
            assert np.allclose(q, raw - loaded, atol=0.002)  # angle = reading - offset
            assert np.allclose(q, allegro.ZERO_POSE_RAD, atol=0.01)  # the hand held still (loose: PD jitter)

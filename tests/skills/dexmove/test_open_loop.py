"""The open-loop baseline: nearest library trajectory, moved into the trial's start frame, replayed."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dexmove.data.library import TrajectoryLibrary, from_frame, relative_target, to_frame
from hardware.allegro import PUSH_POSTURE_RAD, PUSH_POSTURE_TIP_DROP_M, PUSH_POSTURE_TIP_FORWARD_M
from hardware.errors import ConfigError
from hardware.geometry import mat_to_rot6d, quat_to_mat
from hardware.sim import SimRigSettings, build_sim_rig
from skills import MoveGoal, get_skill


def push_library(half_length_m: float) -> TrajectoryLibrary:
    """Two trajectories in the start frame: push +x by 8 cm, and a decoy that pushes -y."""
    r6 = mat_to_rot6d(quat_to_mat(np.array([0.0, 1.0, 0.0, 0.0])))
    x0 = -half_length_m - 0.02 - 0.012 - PUSH_POSTURE_TIP_FORWARD_M
    contact = np.concatenate([PUSH_POSTURE_RAD, r6, [x0, 0.0, 0.015 + PUSH_POSTURE_TIP_DROP_M]])
    frames = 120
    plan = np.repeat(contact[None], frames, axis=0)
    plan[:, 22] = x0 + np.minimum(np.arange(frames) * 0.08 / 30, 0.10)
    decoy = plan.copy()
    decoy[:, 22], decoy[:, 23] = x0, -np.arange(frames) * 0.001
    return TrajectoryLibrary(np.array([[0.08, 0.0, 0.0], [0.0, -0.08, 0.0]]), np.stack([contact, contact]),
                             np.stack([plan, decoy]), np.array([frames, frames]), ["book", "book"])


def test_frame_round_trip_and_relative_target():
    rng = np.random.default_rng(0)
    hand = rng.normal(size=(7, 25))
    back = from_frame(to_frame(hand, np.array([0.1, -0.2]), 0.7), np.array([0.1, -0.2]), 0.7)
    np.testing.assert_allclose(back, hand, atol=1e-12)
    rel = relative_target(np.array([0.1, 0.0, math.pi / 2]), np.array([0.1, 0.2, math.pi / 2 + 0.3]))
    np.testing.assert_allclose(rel, [0.2, 0.0, 0.3], atol=1e-12)


def test_library_save_load_and_missing(tmp_path):
    lib = push_library(0.1)
    lib.save(tmp_path / "library", source="test")
    back = TrajectoryLibrary.load(tmp_path / "library")
    np.testing.assert_allclose(back.plan, lib.plan.astype(np.float32))
    assert back.nearest(np.array([0.07, 0.01, 0.0]), "book") == 0
    with pytest.raises(ConfigError, match="no trajectory library"):
        TrajectoryLibrary.load(tmp_path / "nothing")


def test_open_loop_replays_the_nearest_trajectory_in_the_trial_frame(tmp_path):
    world, rig = build_sim_rig(SimRigSettings(perception="model"))
    scene_book = rig.scene.object("book")
    half = float(np.max(scene_book.local_footprint()[:, 0]))
    push_library(half).save(tmp_path / "library")
    with rig:
        p = world.object_pose("book").position
        yaw0 = world.object_pose("book").yaw
        dx = 0.08 * np.array([math.cos(yaw0), math.sin(yaw0)])
        res = get_skill("move_object_to_pose", method="open_loop", checkpoint_dir=str(tmp_path)).run(
            rig, MoveGoal(object="book", x=float(p[0] + dx[0]), y=float(p[1] + dx[1]), yaw=float(yaw0)))
        moved = world.object_pose("book").position[:2] - p[:2]
    # it pushed along the book's own x axis (the library trajectory), not along the decoy's -y
    along = float(moved @ (dx / np.linalg.norm(dx)))
    assert along > 0.04, f"moved {moved}"
    assert res.metrics["method"] == "open_loop" and res.metrics["retries"] == 0

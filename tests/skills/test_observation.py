"""Observer and History: dataset-named fields, yaw unwrapping, stale and NaN sensors stop the skill."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from dexmove.data.schema import ALL_ARRAYS
from hardware.errors import StaleSensorError
from hardware.geometry import Pose2D
from skills.observation import COMMAND_FIELDS, STEP_FIELDS, History, Observer, PoseAverage


def test_fields_match_the_dataset_schema(sim):
    world, rig = sim
    obs = Observer(rig, "book").read()
    for name, value in obs.arrays().items():
        spec = ALL_ARRAYS[name]
        assert value.shape == spec.shape, name
        assert np.all(np.isfinite(value.astype(float))), name
    book = world.object_pose("book")
    np.testing.assert_allclose(obs.obj_pose[:2], book.position[:2], atol=0.01)


def test_yaw_is_unwrapped_across_reads(sim):
    world, rig = sim
    observer = Observer(rig, "book")
    yaws = []
    for deg in (170, 179, -179, -170):  # crossing +-180 deg must not jump by 2 pi
        x, y = world.object_pose("book").position[:2]
        world.set_object_pose("book", Pose2D(float(x), float(y), math.radians(deg)))
        rig.clock.sleep(1 / 30)
        yaws.append(observer.read().obj_pose[2])
    assert np.all(np.diff(yaws) > 0) and yaws[-1] == pytest.approx(math.radians(190), abs=0.03)


def test_history_pads_with_the_first_frame(sim):
    world, rig = sim
    observer, hist = Observer(rig, "book"), History(5)
    for _ in range(2):
        hist.push(observer.read())
        rig.clock.sleep(1 / 30)
    arrays = hist.arrays()
    assert set(arrays) == set(STEP_FIELDS) | set(COMMAND_FIELDS)
    np.testing.assert_allclose(arrays["wrist_pos_plan"][-1], rig.arm.read_state().target_pose.position, atol=1e-6)
    assert arrays["tactile"].shape == (5, 4, 33, 4)
    np.testing.assert_array_equal(arrays["obj_pose"][0], arrays["obj_pose"][2])


def test_stale_tracker_raises(sim):
    world, rig = sim
    observer = Observer(rig, "book")
    observer.read()
    rig.tracker.stall(1.0)
    rig.clock.sleep(0.5)
    with pytest.raises(StaleSensorError, match="ms old"):
        observer.read()


def test_pose_average_over_seen_frames(sim):
    world, rig = sim
    obs = Observer(rig, "book").read()

    def at(x, yaw, lost=False):
        return dataclasses.replace(obs, obj_pose=np.array([x, 0.2, yaw], np.float32), object_lost=lost)

    avg = PoseAverage(3)
    assert avg.mean() is None
    for x, yaw in ((0.0, 0.0), (0.1, 0.3), (0.2, 0.6), (0.3, 0.9)):  # only the last 3 count
        avg.push(at(x, yaw))
    m = avg.mean()
    assert m.x == pytest.approx(0.2) and m.y == pytest.approx(0.2) and m.yaw == pytest.approx(0.6)
    avg.push(at(9.0, 9.0, lost=True))  # a held pose is not a measurement
    assert avg.mean() is None
    assert avg.mean(require_latest=False).x == pytest.approx(0.2)
    avg.push(at(0.4, 1.2))
    assert avg.mean().x == pytest.approx(0.3)
    with pytest.raises(ValueError, match="length"):
        PoseAverage(0)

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


def test_a_lost_object_in_contact_moves_with_the_wrist():
    """Dead reckoning while the tracker has lost the object: with a finger on it, its last seen pose follows
    the wrist's planar motion (translation and turn); without contact it stays where it was seen."""
    from skills.observation import ObjectReading

    observer = Observer(None, "book")  # the estimator alone: no sensor is read
    seen = Pose2D(0.3, 0.1, 0.2)
    assert observer.dead_reckon(ObjectReading(seen, 0.0, False), Pose2D(0.2, 0.1, 0.0), True) == seen
    lost = ObjectReading(seen, 0.0, True)  # the tracker keeps reporting the last pose
    moved = observer.dead_reckon(lost, Pose2D(0.25, 0.1, 0.0), True)  # the wrist pushed 5 cm along x
    assert moved.x == pytest.approx(0.35) and moved.y == pytest.approx(0.1) and moved.yaw == pytest.approx(0.2)
    turned = observer.dead_reckon(lost, Pose2D(0.25, 0.1, math.pi / 2), True)  # a quarter turn about the wrist
    assert turned.x == pytest.approx(0.25) and turned.y == pytest.approx(0.2) and turned.yaw == pytest.approx(0.2 + math.pi / 2)
    still = observer.dead_reckon(lost, Pose2D(0.0, 0.0, 0.0), False)  # released: it stays
    assert still == turned
    again = Pose2D(0.26, 0.21, 1.7)
    assert observer.dead_reckon(ObjectReading(again, 0.0, False), Pose2D(0.0, 0.0, 0.0), True) == again


def test_the_lost_time_out_is_longer_while_a_finger_touches():
    from types import SimpleNamespace

    from skills.dexmove.checks import check_object_lost
    from skills.dexmove.config import MoveConfig

    cfg = MoveConfig()

    def steps_until_lost(in_contact: bool) -> int:
        state, obs = SimpleNamespace(lost_s=0.0), SimpleNamespace(object_lost=True, in_contact=np.array([in_contact] * 4))
        for k in range(1, 200):
            if check_object_lost(state, obs, cfg, 0.0) == "object_lost":
                return k
        raise AssertionError("never lost")

    assert abs(steps_until_lost(False) / 30 - cfg.object_lost_s) <= 1 / 30 + 1e-9  # control steps at 30 Hz
    assert abs(steps_until_lost(True) / 30 - cfg.object_lost_contact_s) <= 1 / 30 + 1e-9
    assert cfg.object_lost_contact_s > cfg.object_lost_s

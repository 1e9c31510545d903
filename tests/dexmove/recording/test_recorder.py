"""DemoRecorder against the interfaces: human demonstrations (tactile + tracker only) and its errors.

The simulated devices stand in for the wearable device and the tracker (the recorder sees interfaces)."""

from __future__ import annotations

import numpy as np
import pytest

from dexmove.data import EpisodeStore
from dexmove.recording import DemoRecorder
from dexmove.recording.human_demo import record_human_demo
from hardware.errors import ConfigError, DeviceError
from hardware.geometry import Pose2D
from hardware.sim import SimRigSettings, build_sim_rig


@pytest.fixture(scope="module")
def sim():
    world, rig = build_sim_rig(SimRigSettings(perception="model"))
    with rig:
        yield world, rig


def test_human_demo_round_trips(tmp_path, sim):
    world, rig = sim
    store = EpisodeStore.create(tmp_path / "h", {"t": 1})
    idx = record_human_demo(store, rig.tactile, rig.tracker, rig.clock, "book", Pose2D(0.0, -0.2, 0.3), 0.5)
    back = EpisodeStore.open(tmp_path / "h")
    ep, meta = back.episode(idx), back.meta(idx)
    assert meta["kind"] == "human_demo" and meta["num_frames"] == 15
    assert ep["tactile"].shape == (15, 4, 33, 4)
    np.testing.assert_allclose(ep["target"], [0.0, -0.2, 0.3], atol=1e-6)
    # a human demo has no robot arrays: they are stored as zeros
    assert np.all(ep["a_hand"] == 0) and np.all(ep["wrist_pos"] == 0)
    np.testing.assert_allclose(ep["obj_pose"][0, :2], rig.tracker.read()["book"].pose2d.xy, atol=1e-3)


def test_recorder_errors(tmp_path, sim):
    _, rig = sim
    store = EpisodeStore.create(tmp_path / "e", {})
    with pytest.raises(ConfigError, match="pass arm and hand"):
        DemoRecorder(store, "sim_demo", rig.tactile, rig.tracker)
    with pytest.raises(ConfigError, match="kind must be"):
        DemoRecorder(store, "synthesis", rig.tactile, rig.tracker)  # type: ignore[arg-type]
    rec = DemoRecorder(store, "human_demo", rig.tactile, rig.tracker)
    with pytest.raises(ConfigError, match="unknown object 'piano'"):
        rec.start("piano")
    with pytest.raises(DeviceError, match="start"):
        rec.capture()
    rec.start("book")
    with pytest.raises(DeviceError, match="no frames"):
        rec.finish(Pose2D(0, 0, 0), 0)

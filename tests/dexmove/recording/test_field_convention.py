"""Simulated, processed and recorded tactile fields share shape, channel order and normalisation.

The processed path is the real one: the USB tactile driver plays rendered sensor videos, the recorder
stores its frames; the simulated path is the scripted expert's sim_demo episode."""

from __future__ import annotations

import numpy as np
import pytest

from dexmove.data import EpisodeStore
from dexmove.recording import SimDemoConfig, record_sim_demos
from dexmove.recording.human_demo import record_human_demo
from dexmove.tactile import DepthLUT, Indenter, Press, SensorRenderer
from dexmove.tactile.samples import write_video
from dexmove_app.rig import load_scene_arg
from hardware.allegro import FINGERS
from hardware.drivers.tactile_usb import TactileUSBConfig, USBTactileSensor
from hardware.geometry import Pose2D
from hardware.sim import SimRigSettings, build_sim_rig
from hardware.tactile_layout import TactileScales


def _convention(V: np.ndarray, depth_m: np.ndarray) -> None:
    """V (T, 4, 33, 4): unit-or-zero directions, magnitudes and normals in [0, 1], and the normal
    channel never deeper than the finger's indentation G (T, 4)."""
    assert V.shape[1:] == (4, 33, 4)
    mag = np.linalg.norm(V[..., :2].astype(np.float32), axis=-1)
    assert np.all((np.abs(mag - 1) < 2e-3) | (mag == 0))
    assert V[..., 2:].min() >= 0 and V[..., 2:].max() <= 1
    assert np.all(V[..., 3].astype(np.float32) * TactileScales().depth_scale_m <= depth_m[..., None] + 1e-4)
    assert V[..., 3].max() > 0.05 and V[..., 2].max() > 0.05  # both normal and shear channels carry signal


@pytest.fixture(scope="module")
def processed_store(tmp_path_factory):
    d = tmp_path_factory.mktemp("processed")
    r = SensorRenderer(seed=3)
    for k, f in enumerate(FINGERS):
        frames = [r.render().image for _ in range(4)]
        frames += [r.render([Press.at(r.model, 0.4, k, 5e-4 * (1 + t / 8), Indenter("flat"), (3e-4, 0))]).image
                   for t in range(8)]
        write_video(d / f"{f}.avi", frames)
    x = np.linspace(0, 0.004, 200)
    DepthLUT(r.true_relative_difference(x), x).save(d / "lut.json")
    cfg = TactileUSBConfig(lut="lut.json", fingers={f: {"device": f"{f}.avi"} for f in FINGERS},
                           reference_frames=4, loop_video=True, stale_after_s=5.0)
    world, rig = build_sim_rig(SimRigSettings(perception="model"))
    store = EpisodeStore.create(d / "store", {"t": "processed"})
    with USBTactileSensor(cfg, base_dir=d) as sensor, rig:
        # the videos' unloaded first frames became the reference at connect
        idx = record_human_demo(store, sensor, rig.tracker, rig.clock, "book", Pose2D(0, -0.2, 0), 0.2,
                                reset_reference=False)
        last = np.stack([p.reading.field for p in sensor.last_processed])
    return EpisodeStore.open(d / "store").episode(idx), last


def test_processed_and_recorded_fields_agree(processed_store):
    ep, last = processed_store
    assert ep["tactile"].dtype == np.float16
    np.testing.assert_allclose(ep["tactile"][-1].astype(np.float32), last, atol=2e-3)
    _convention(ep["tactile"], ep["force"])


def test_simulated_recorded_field_has_the_same_convention(tmp_path, processed_store):
    record_sim_demos(tmp_path / "sim", load_scene_arg(None), SimDemoConfig(episodes=3, seed=1, objects=("book",)))
    store = EpisodeStore.open(tmp_path / "sim")
    assert store.num_episodes >= 1
    sim_ep = store.episode(0)
    proc_ep, _ = processed_store
    assert sim_ep["tactile"].shape[1:] == proc_ep["tactile"].shape[1:]
    assert sim_ep["tactile"].dtype == proc_ep["tactile"].dtype
    _convention(sim_ep["tactile"], sim_ep["force"])

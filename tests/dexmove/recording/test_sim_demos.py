"""Simulated demonstrations: the scripted expert's episodes round-trip through the store; resume; CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from dexmove.data import EpisodeStore
from dexmove.recording import SimDemoConfig, record_sim_demos, sample_push
from dexmove_app.cli.main import app
from dexmove_app.rig import load_scene_arg
from hardware.errors import ConfigError
from hardware.tactile_layout import NUM_CHANNELS, NUM_MARKERS


@pytest.fixture(scope="module")
def scene():
    return load_scene_arg(None)


@pytest.fixture(scope="module")
def store_dir(tmp_path_factory, scene):
    out = tmp_path_factory.mktemp("demos") / "store"
    summary = record_sim_demos(out, scene, SimDemoConfig(episodes=3, seed=5, flush_every=2))
    assert summary.accepted_now + summary.rejected_now == 3
    return out


def test_recorded_demo_round_trips_through_the_store(store_dir):
    store = EpisodeStore.open(store_dir)
    assert store.num_episodes >= 2
    for i in range(store.num_episodes):
        meta = store.meta(i)
        ep = store.episode(i)
        T = meta["num_frames"]
        assert meta["kind"] == "sim_demo" and T >= 20
        assert abs(meta["frame_hz"] - 30.0) < 0.5
        assert ep["tactile"].shape == (T, 4, NUM_MARKERS, NUM_CHANNELS) and ep["tactile"].dtype == np.float16
        assert ep["obj_pose"].shape == (T, 3) and ep["a_hand"].shape == (T, 16) and ep["wrist_pos"].shape == (T, 3)
        # the expert pushed: contact, pressing, and a moved object; the target is the reached pose
        assert ep["in_contact"].any() and ep["force"].max() > 2e-4
        np.testing.assert_allclose(ep["target"], ep["obj_pose"][-1], atol=2e-3)
        np.testing.assert_allclose(ep["obj_init"], ep["obj_pose"][0], atol=1e-6)
        assert np.linalg.norm(ep["obj_pose"][-1, :2] - ep["obj_pose"][0, :2]) > 0.025
        V = ep["tactile"].astype(np.float32)
        assert np.abs(V).max() <= 1.0 and V[..., 2:].min() >= 0 and V[..., 3].max() > 0.1
        # contact points only where in contact
        assert np.all(ep["contact_pos"][~ep["in_contact"]] == 0)
        assert bool(ep["success"]) and int(ep["unit_id"]) in range(3)


def test_resume_runs_only_the_missing_units(store_dir, scene):
    before = EpisodeStore.open(store_dir)
    n0, f0 = before.num_episodes, before.num_frames
    s = record_sim_demos(store_dir, scene, SimDemoConfig(episodes=4, seed=5, flush_every=2), resume=True)
    assert s.skipped_done == 3 and s.accepted_now + s.rejected_now == 1
    after = EpisodeStore.open(store_dir)
    assert after.num_episodes == n0 + s.accepted_now and after.num_frames >= f0
    with pytest.raises(ConfigError, match="another configuration"):
        record_sim_demos(store_dir, scene, SimDemoConfig(episodes=4, seed=6), resume=True)


def test_pushes_are_reproducible_per_unit(scene):
    a = sample_push(scene, np.random.default_rng([0, 7]))
    b = sample_push(scene, np.random.default_rng([0, 7]))
    assert a == b and -0.35 <= a.heading_rad <= 0.35


def test_unknown_object_is_a_clear_error(tmp_path, scene):
    with pytest.raises(ConfigError, match="unknown objects \\['piano'\\]"):
        record_sim_demos(tmp_path / "x", scene, SimDemoConfig(episodes=1, objects=("piano",)))


def test_cli_record_demo_sim(tmp_path):
    r = CliRunner().invoke(app, ["record", "demo", "--sim", "--episodes", "1", "--objects", "book", "--out",
                                 str(tmp_path / "d"), "--json"])
    assert r.exit_code == 0, r.output
    summary = json.loads(r.stdout[r.stdout.index("{"):])
    assert summary["episodes"] == 1 and summary["frames"] > 20


def test_cli_record_demo_needs_one_source(tmp_path):
    r = CliRunner().invoke(app, ["record", "demo", "--out", str(tmp_path / "d")])
    assert r.exit_code == 2 and "exactly one of --sim or --hardware" in r.output


def test_ctrl_c_keeps_the_buffered_episodes(tmp_path, scene):
    """Interrupted after two units with a flush every 16: both episodes are in the store, and resume skips them."""
    seen = []

    def interrupt_after_two(unit, stats):
        seen.append(stats["accepted"])
        if len(seen) == 2:
            raise KeyboardInterrupt

    out = tmp_path / "store"
    with pytest.raises(KeyboardInterrupt):
        record_sim_demos(out, scene, SimDemoConfig(episodes=5, seed=5, flush_every=16), on_unit=interrupt_after_two)
    store = EpisodeStore.open(out)
    assert store.num_episodes == sum(seen) >= 1
    assert set(store.done_units()) == {0, 1}

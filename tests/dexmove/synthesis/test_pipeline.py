"""Work units and the resumable dataset: determinism, the schema, success marking, kill and resume."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dexmove.data.schema import REQUIRED
from dexmove.data.store import EpisodeStore
from dexmove.synthesis import run_unit, synthesize
from dexmove.synthesis.config import SynthConfig
from hardware.errors import ConfigError

from .conftest import TINY, assert_same_store


def test_a_unit_is_deterministic_and_fills_every_schema_array():
    a = run_unit(0, 0, TINY)
    b = run_unit(0, 0, TINY)
    assert a.episodes, a.stats
    assert len(a.episodes) == len(b.episodes)
    for ea, eb in zip(a.episodes, b.episodes, strict=True):
        assert ea.meta == eb.meta
        for k in ea.arrays:
            np.testing.assert_array_equal(ea.arrays[k], eb.arrays[k], err_msg=k)
    ep = a.episodes[0]
    assert set(REQUIRED["synthesis"]) <= set(ep.arrays)
    T = ep.num_frames
    assert ep.arrays["tactile"].shape == (T, 4, 33, 4) and ep.arrays["point_cloud"].shape == (1024, 3)
    # frame 0 is the contact pose; the measured object starts where it was placed
    np.testing.assert_allclose(ep.arrays["obj_pose"][0], ep.arrays["obj_init"], atol=1e-4)
    np.testing.assert_allclose(ep.arrays["contact_hand"][:16], ep.arrays["a_hand_plan"][0], atol=1e-6)
    assert ep.arrays["in_contact"][1:].any()  # the fingers touch the object during the replay
    # success is what the thresholds say about the final error
    pos, yaw = ep.arrays["final_error"]
    start, goal = ep.arrays["obj_init"], ep.arrays["target"]
    ok_pos = pos <= max(0.1 * math.hypot(*(goal[:2] - start[:2])), 0.01)
    ok_yaw = yaw <= max(0.1 * abs(goal[2] - start[2]), math.radians(3))
    assert bool(ep.arrays["success"]) == (ok_pos and ok_yaw and ep.meta["replay"] == "ok")
    stats = a.stats
    assert stats["contact_candidates"] == TINY.contact.candidates
    assert stats["replayed"] == sum(v for k, v in stats.items() if k.startswith("replay_"))


def test_default_config_keeps_only_successes():
    res = run_unit(0, 3, TINY.with_overrides(keep_rejected=False))
    assert all(bool(e.arrays["success"]) for e in res.episodes)
    assert res.stats["accepted"] == len(res.episodes)


def test_killed_then_resumed_equals_uninterrupted(tmp_path):
    full = synthesize(tmp_path / "full", TINY, episodes=5, seed=0)
    assert full.episodes == 5

    def kill_after_two(progress):
        if progress.units == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        synthesize(tmp_path / "cut", TINY, episodes=5, seed=0, on_progress=kill_after_two)
    cut = EpisodeStore.open(tmp_path / "cut")
    assert len(cut.units) == 2 and cut.num_episodes < 5
    with pytest.raises(ConfigError, match="--resume"):
        synthesize(tmp_path / "cut", TINY, episodes=5, seed=0)
    with pytest.raises(ConfigError, match="another configuration"):
        synthesize(tmp_path / "cut", TINY, episodes=5, seed=1, resume=True)
    synthesize(tmp_path / "cut", TINY, episodes=5, seed=0, resume=True)
    assert_same_store(tmp_path / "full", tmp_path / "cut")
    st = EpisodeStore.open(tmp_path / "full")
    assert st.num_episodes == 5  # exactly N, even when the last unit had more
    ids = st.episode_array("unit_id")
    assert np.all(np.diff(ids) >= 0)  # committed in unit order
    assert sorted(int(u["unit_id"]) for u in st.units) == list(range(len(st.units)))  # no gaps


def test_config_round_trip_and_errors():
    cfg = SynthConfig()
    assert SynthConfig.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(ConfigError, match="unknown keys"):
        SynthConfig.from_dict({"contakt": {}})
    with pytest.raises(ConfigError, match="contact.candidates"):
        SynthConfig.from_dict({"contact": {"candidates": 0}})


def test_configs_stored_before_a_field_existed_keep_their_meaning():
    old = SynthConfig().to_dict()
    del old["targets"]["peak_rotation_speed_m_s"]
    cfg = SynthConfig.from_dict(old)
    assert cfg.targets.peak_rotation_speed_m_s == cfg.targets.peak_speed_m_s


def test_with_arm_reach_only_plans_the_fr3_can_follow_are_kept():
    from dexmove.synthesis.pipeline import _arm_reach
    from dexmove.synthesis.trajectory import arm_can_follow

    reach = _arm_reach()
    down = np.array([0.0, 1.0, 0.0, 0.0])
    path = lambda x0, x1: np.array([[x, 0.0, 0.25, *down] for x in np.linspace(x0, x1, 23)])  # noqa: E731
    assert arm_can_follow(path(-0.40, -0.20), reach)  # in front of the arm
    assert not arm_can_follow(path(-0.20, 0.45), reach)  # out to 1.15 m from its base
    free, armed = run_unit(0, 0, TINY), run_unit(0, 0, TINY.with_overrides(arm_reach=True))
    # the check draws no random numbers: the same plans, the reachable ones replayed
    assert armed.stats["plans"] == free.stats["plans"]
    assert armed.stats["replayed"] + armed.stats.get("plans_arm_reach", 0) == free.stats["replayed"]


@pytest.mark.render
def test_camera_clouds_are_stored_beside_the_model_cloud_and_change_nothing_else():
    plain, cams = run_unit(0, 0, TINY), run_unit(0, 0, TINY.with_overrides(camera_clouds=True))
    assert plain.episodes and len(plain.episodes) == len(cams.episodes)
    for a, b in zip(plain.episodes, cams.episodes, strict=True):
        assert "point_cloud_camera" not in a.arrays and a.meta["camera_cloud"] is False
        for k in a.arrays:  # the option's own random stream: every other draw is the same
            np.testing.assert_array_equal(a.arrays[k], b.arrays[k], err_msg=k)
        cam, model = b.arrays["point_cloud_camera"], b.arrays["point_cloud"]
        assert b.meta["camera_cloud"] is True and cam.shape == model.shape == (1024, 3)
        assert not np.allclose(cam, model)
        # the cameras' cloud is of the same object: centroids a few mm apart, the top within the noise
        assert np.linalg.norm(cam.mean(axis=0)[:2] - model.mean(axis=0)[:2]) < 0.015
        assert abs(np.percentile(cam[:, 2], 95) - model[:, 2].max()) < 0.01
    assert "camera_clouds" not in TINY.to_dict()  # datasets made before the option keep their hash
    assert SynthConfig.from_dict(TINY.with_overrides(camera_clouds=True).to_dict()).camera_clouds

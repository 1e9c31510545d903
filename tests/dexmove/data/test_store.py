"""The zarr episode store: validation, commit protocol, crash safety and streaming reads."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dexmove.data import ALL_ARRAYS, EPISODE_ARRAYS, STEP_ARRAYS, Episode, EpisodeStore
from dexmove.data.schema import REQUIRED, schema_table_markdown
from hardware.errors import ConfigError


def make_episode(unit_id: int, frames: int = 12, kind: str = "synthesis", seed: int = 0) -> Episode:
    rng = np.random.default_rng([seed, unit_id])
    arrays = {}
    for spec in STEP_ARRAYS + EPISODE_ARRAYS:
        if spec.name not in REQUIRED[kind]:
            continue
        shape = (frames, *spec.shape) if spec.per == "step" else spec.shape
        if spec.dtype == "bool":
            arrays[spec.name] = rng.random(shape) > 0.5
        else:
            arrays[spec.name] = rng.uniform(-1, 1, shape).astype(spec.dtype)
    arrays["unit_id"] = np.int64(unit_id)
    return Episode(kind, arrays, {"seed": seed, "object": f"obj{unit_id}"})


def test_round_trip_keeps_values_and_order(tmp_path):
    eps = [make_episode(i, frames=5 + i) for i in range(7)]
    with EpisodeStore.create(tmp_path / "ds", {"preset": "test"}, flush_every=3) as store:
        for ep in eps:
            store.append(ep, {"stage": "accepted"})
    store = EpisodeStore.open(tmp_path / "ds")
    assert store.num_episodes == 7
    assert store.num_frames == sum(5 + i for i in range(7))
    for i, ep in enumerate(eps):
        got = store.episode(i)
        for name, value in ep.arrays.items():
            want = np.asarray(value).astype(ALL_ARRAYS[name].dtype)
            np.testing.assert_array_equal(got[name], want, err_msg=name)
        assert store.meta(i)["object"] == f"obj{i}"
        assert store.meta(i)["num_frames"] == 5 + i
    assert store.done_units() == set(range(7))
    # step_slice reads across episode boundaries in stored order
    s0, _ = store.episode_bounds(2)
    _, e1 = store.episode_bounds(3)
    np.testing.assert_array_equal(store.step_slice("obj_pose", s0, e1)[:7], eps[2].arrays["obj_pose"])


def test_missing_optional_arrays_are_zero_and_required_are_enforced(tmp_path):
    store = EpisodeStore.create(tmp_path / "ds")
    demo = make_episode(0, kind="human_demo")
    store.append(demo)
    store.flush()
    got = store.episode(0)
    assert np.all(got["a_hand"] == 0) and got["a_hand"].shape == (12, 16)
    bad = make_episode(1, kind="human_demo")
    del bad.arrays["tactile"]
    with pytest.raises(ValueError, match="must provide.*tactile"):
        store.append(bad)


@pytest.mark.parametrize("mutate, message", [
    (lambda a: a.__setitem__("tactile", np.zeros((12, 4, 33))), r"'tactile' has shape \(12, 4, 33\), expected \(T, 4, 33, 4\)"),
    (lambda a: a.__setitem__("force", np.zeros((11, 4))), r"'force' has 11 frames, others have 12"),
    (lambda a: a["obj_pose"].__setitem__((3, 0), np.nan), r"'obj_pose' contains NaN"),
    (lambda a: a.__setitem__("bogus", np.zeros(3)), r"not in the schema: \['bogus'\]"),
])
def test_bad_episodes_are_rejected_with_the_array_named(tmp_path, mutate, message):
    store = EpisodeStore.create(tmp_path / "ds")
    ep = make_episode(0)
    mutate(ep.arrays)
    with pytest.raises(ValueError, match=message):
        store.append(ep)
    assert store.num_episodes == 0


def test_crash_mid_flush_loses_only_uncommitted_episodes(tmp_path):
    path = tmp_path / "ds"
    store = EpisodeStore.create(path, flush_every=2)
    for i in range(4):
        store.append(make_episode(i), {"stage": "accepted"})
    # a crash while flushing episode 4: arrays and ends are written, its commit line is cut short
    meta_before = (path / "episodes.jsonl").read_text()
    store.append(make_episode(4))
    store.flush()
    (path / "episodes.jsonl").write_text(meta_before + '{"kind": "synthesis", "num_fr')
    reopened = EpisodeStore.open(path, mode="a", flush_every=2)
    assert reopened.num_episodes == 4
    assert reopened.done_units() == {0, 1, 2, 3}
    # the torn line was cut, the next flush overwrites the orphaned arrays
    assert (path / "episodes.jsonl").read_text() == meta_before
    reopened.append(make_episode(4))
    reopened.append(make_episode(5))
    reopened.close()
    final = EpisodeStore.open(path)
    assert final.num_episodes == 6
    for line in (path / "episodes.jsonl").read_text().splitlines():
        json.loads(line)
    np.testing.assert_array_equal(final.episode(5)["force"], make_episode(5).arrays["force"])


def test_create_refuses_existing_and_resume_checks_the_config(tmp_path):
    path = tmp_path / "ds"
    EpisodeStore.create(path, {"episodes": 10}).close()
    with pytest.raises(ConfigError, match="already exists.*--resume"):
        EpisodeStore.create(path, {"episodes": 10})
    assert EpisodeStore.create(path, {"episodes": 10}, exist_ok=True).num_episodes == 0
    with pytest.raises(ConfigError, match="another configuration"):
        EpisodeStore.create(path, {"episodes": 11}, exist_ok=True)
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "x.txt").write_text("x")
    with pytest.raises(ConfigError, match="not empty"):
        EpisodeStore.create(tmp_path / "junk")
    with pytest.raises(ConfigError, match="no DexMove dataset"):
        EpisodeStore.open(tmp_path / "nothing")


def test_rejected_units_are_logged_and_read_only_store_refuses_writes(tmp_path):
    store = EpisodeStore.create(tmp_path / "ds")
    store.mark_unit(3, accepted=False, stats={"stage": "contact", "reason": "penetration"})
    store.append(make_episode(4), {"stage": "accepted"})
    store.close()
    ro = EpisodeStore.open(tmp_path / "ds")
    assert ro.done_units() == {3, 4}
    assert [(u["unit_id"], u["accepted"], u["stage"]) for u in ro.units] == [(3, False, "contact"), (4, True, "accepted")]
    with pytest.raises(ConfigError, match="read-only"):
        ro.append(make_episode(5))


def test_schema_table_lists_every_array():
    table = schema_table_markdown()
    for name in ALL_ARRAYS:
        assert f"`{name}`" in table

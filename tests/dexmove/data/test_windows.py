"""The streaming window reader: window contents and padding, splits, seeding, bounded memory."""

from __future__ import annotations

import numpy as np
import pytest

from dexmove.data import EpisodeStore
from dexmove.data.windows import WindowReader, WindowSpec
from hardware.errors import ConfigError
from tests.dexmove.nets.synthetic import make_store

SPEC = WindowSpec(3, 2, ("obj_pose", "force"), ("target",))


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    return make_store(tmp_path_factory.mktemp("win") / "ds", episodes=9, frames=10)


def _all(reader: WindowReader) -> dict[str, np.ndarray]:
    parts = list(reader.batches(epochs=1))
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def test_windows_match_the_episodes_with_padding(store):
    s = EpisodeStore.open(store)
    reader = WindowReader([store], SPEC, 7, "all", block_frames=25, shuffle_buffer=16)
    got = _all(reader)
    total = sum(int(m["num_frames"]) - 1 for m in s.metas)
    assert len(got["hist_mask"]) == total  # every frame but each episode's last is a window, once
    # locate each window by its unique current object pose and compare with a direct read
    for i in range(s.num_episodes):
        ep = s.episode(i, ["obj_pose", "force", "target"])
        T = len(ep["obj_pose"])
        for t in range(T - 1):
            row = np.nonzero(np.all(got["hist.obj_pose"][:, -1] == ep["obj_pose"][t], axis=1))[0]
            assert len(row) == 1
            r = row[0]
            h_idx = np.clip(np.arange(t - 2, t + 1), 0, None)
            f_idx = np.clip(np.arange(t + 1, t + 3), None, T - 1)
            assert np.array_equal(got["hist.force"][r], ep["force"][h_idx])
            assert np.array_equal(got["fut.obj_pose"][r], ep["obj_pose"][f_idx])
            assert np.array_equal(got["hist_mask"][r], np.arange(t - 2, t + 1) >= 0)
            assert np.array_equal(got["fut_mask"][r], np.arange(t + 1, t + 3) <= T - 1)
            assert np.array_equal(got["ep.target"][r], ep["target"])


def test_splits_are_disjoint_and_cover_the_store(store):
    tr = WindowReader([store], SPEC, 5, "train", val_fraction=0.2)
    va = WindowReader([store], SPEC, 5, "val", val_fraction=0.2)
    assert tr.num_episodes == 7 and va.num_episodes == 2
    a, b = _all(tr), _all(va)
    keys_a = {tuple(x) for x in a["ep.target"]}
    keys_b = {tuple(x) for x in b["ep.target"]}
    assert keys_a.isdisjoint(keys_b) and len(keys_a) == 7 and len(keys_b) == 2


def test_reader_is_seeded_and_shuffles(store):
    a = next(WindowReader([store], SPEC, 8, seed=3).batches())
    b = next(WindowReader([store], SPEC, 8, seed=3).batches())
    c = next(WindowReader([store], SPEC, 8, seed=4).batches())
    assert all(np.array_equal(a[k], b[k]) for k in a)
    assert not np.array_equal(a["hist.obj_pose"], c["hist.obj_pose"])
    # samples come from several episodes, not one after another
    assert len({tuple(t) for t in a["ep.target"]}) > 2


def test_reader_streams_blocks_instead_of_loading_the_store(store, monkeypatch):
    s = EpisodeStore.open(store)
    reads = []
    orig = EpisodeStore.step_slice

    def spy(self, name, start, end):
        reads.append(end - start)
        return orig(self, name, start, end)

    monkeypatch.setattr(EpisodeStore, "step_slice", spy)
    reader = WindowReader([s], SPEC, 4, "all", block_frames=20, shuffle_buffer=8)
    it = reader.batches()
    next(it)
    assert reads and max(reads) <= 20 and sum(reads) < 2 * s.num_frames / 2  # a few blocks, not all
    assert len(reader.blocks) >= s.num_frames // 20


def test_ddp_ranks_read_disjoint_blocks(store):
    r0 = WindowReader([store], SPEC, 4, "all", block_frames=20, rank=0, world_size=2)
    r1 = WindowReader([store], SPEC, 4, "all", block_frames=20, rank=1, world_size=2)
    s0 = {(b.store, b.start) for b in r0.blocks}
    s1 = {(b.store, b.start) for b in r1.blocks}
    assert s0 and s1 and s0.isdisjoint(s1)


def test_episode_samples_and_kind_filter(store, tmp_path):
    spec = WindowSpec(0, 0, (), ("point_cloud", "contact_hand"), kinds=("synthesis",))
    got = _all(WindowReader([store], spec, 4, "all"))
    assert got["ep.point_cloud"].shape == (9, 1024, 3)
    demos = make_store(tmp_path / "demo", episodes=3, frames=8, kind="sim_demo")
    with pytest.raises(ConfigError, match=r"no all episodes of kind \['synthesis'\]"):
        WindowReader([demos], spec, 4, "all")
    with pytest.raises(ConfigError, match="unknown array 'forces'"):
        WindowSpec(2, 2, ("forces",), ())

"""Expert labels (DAgger): 'relabel' episodes, their windows, and stores older than the label arrays."""

from __future__ import annotations

import numpy as np
import pytest

from dexmove.data import Episode, EpisodeStore
from dexmove.data.schema import LABEL_ARRAYS, LABEL_HORIZON
from dexmove.data.windows import WindowReader, WindowSpec
from dexmove.nets.configs import PolicyConfig
from dexmove.training.specs import window_spec
from hardware.errors import ConfigError
from tests.dexmove.nets.synthetic import synthetic_episode

H = LABEL_HORIZON


def relabel_episode(unit_id: int, frames: int = 20, every: int = 5) -> Episode:
    """A rollout episode with labels at every ``every``-th frame: the label at frame t is the constant
    1000 + t (so a window can say where its future came from)."""
    ep = synthetic_episode(unit_id, frames, kind="rollout")
    arrays = dict(ep.arrays)
    has = np.zeros(frames, bool)
    has[::every] = True
    arrays["has_label"] = has
    for spec in LABEL_ARRAYS[1:]:
        lab = np.zeros((frames, *spec.shape), np.float32)
        lab[has] = (1000.0 + np.flatnonzero(has)).reshape(-1, *[1] * len(spec.shape))
        arrays[spec.name] = lab
    return Episode("relabel", arrays, {})


def test_relabel_windows_sample_only_labelled_frames_and_read_the_label_as_future(tmp_path):
    with EpisodeStore.create(tmp_path / "d", {"t": 1}) as store:
        for i in range(3):
            store.append(relabel_episode(i), {"ok": True})
        store.append(synthetic_episode(3, 20, kind="rollout"), {"ok": True})
    spec = window_spec("policy", PolicyConfig())
    reader = WindowReader([tmp_path / "d"], spec, batch_size=1000, split="all")
    b = next(reader.batches(epochs=1))
    labelled = b["fut.a_hand_plan"][:, 0, 0] >= 1000
    # 3 relabel episodes x 4 labelled frames; the plain rollout gives every frame but its last (19)
    assert labelled.sum() == 12 and (~labelled).sum() == 19
    for name in ("a_hand_plan", "wrist_pos_plan", "wrist_rot6d_plan", "p_hand", "force"):
        v = b[f"fut.{name}"][labelled].reshape(12, H, -1)
        assert np.all(v == v[:, :1, :1])  # the whole future is the one stored label
    assert b["fut_mask"][labelled].all()
    # the history is what happened: the frame's own measured arrays (not the label)
    t = b["fut.a_hand_plan"][labelled][:, 0, 0] - 1000
    assert set(t.astype(int).tolist()) == {0, 5, 10, 15}
    assert np.all(b["hist.a_hand"][labelled] < 100)


def test_label_spec_is_checked():
    with pytest.raises(ConfigError, match="label pair"):
        WindowSpec(2, H, ("obj_pose",), ("target",), labels=(("force", "force_label"),))
    with pytest.raises(ConfigError, match="expert labels cover"):
        WindowSpec(2, 3, ("force",), ("target",), labels=(("force", "force_label"),))


def test_store_older_than_the_label_arrays_reads_zeros_and_refuses_labels(tmp_path):
    import zarr

    with EpisodeStore.create(tmp_path / "old", {"t": 2}) as store:
        store.append(synthetic_episode(0, 12, kind="rollout"), {"ok": True})
    root = zarr.open_group(str(tmp_path / "old"), mode="r+")
    for spec in LABEL_ARRAYS:  # what a store written before the label arrays looks like
        del root[f"steps/{spec.name}"]
    old = EpisodeStore.open(tmp_path / "old", mode="a")
    assert not old.has_array("has_label") and old.has_array("a_hand")
    assert old.episode(0)["a_hand_label"].shape == (12, H, 16)
    assert not old.step_slice("has_label", 0, 12).any()
    old.append(synthetic_episode(1, 12, kind="rollout"), {"ok": True})  # unlabelled episodes still append
    old.flush()
    assert EpisodeStore.open(tmp_path / "old").num_episodes == 2
    old.append(relabel_episode(2, 12))
    with pytest.raises(ConfigError, match="predates array"):
        old.flush()
    reader = WindowReader([tmp_path / "old"], window_spec("policy", PolicyConfig()), batch_size=4, split="all")
    assert reader.num_episodes == 2


def test_store_older_than_the_camera_cloud_reads_zeros_and_refuses_one(tmp_path):
    import zarr

    with EpisodeStore.create(tmp_path / "old", {"t": 3}) as store:
        store.append(synthetic_episode(0, 12, kind="rollout"), {"ok": True})
    del zarr.open_group(str(tmp_path / "old"), mode="r+")["episodes/point_cloud_camera"]
    old = EpisodeStore.open(tmp_path / "old", mode="a")
    assert not old.has_array("point_cloud_camera")
    assert old.episode(0)["point_cloud_camera"].shape == (1024, 3) and not old.episode_array("point_cloud_camera").any()
    old.append(synthetic_episode(1, 12, kind="rollout"), {"ok": True})
    old.flush()
    ep = synthetic_episode(2, 12, kind="rollout")
    ep.arrays["point_cloud_camera"] = np.ones((1024, 3), np.float32)
    old.append(ep, {"ok": True})
    with pytest.raises(ConfigError, match="predates array 'point_cloud_camera'"):
        old.flush()

"""The LeRobot v3.0 export: the files, schema, values, episode boundaries, stats and tasks read back with
pyarrow, pandas, Hugging Face ``datasets`` (as LeRobot loads them) and, where it installs, ``lerobot``."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from dexmove.data import Episode, EpisodeStore
from dexmove.data.lerobot import (
    CODEBASE_VERSION,
    FEATURES,
    QUANTILES,
    aggregate_stats,
    export_lerobot,
    feature_stats,
    task_text,
)
from hardware.allegro import JOINT_NAMES
from hardware.errors import ConfigError
from tests.dexmove.nets.synthetic import synthetic_episode

pa = pytest.importorskip("pyarrow", reason="the LeRobot export needs pyarrow (pip install 'dexmove[lerobot]')")
pq = pytest.importorskip("pyarrow.parquet", reason="the LeRobot export needs pyarrow")

OBJECTS = ("book", {"name": "mouse", "source": "scene"}, None)
"""How producers store the object: a name (demos, rollouts), parameters with a name (synthesis), none."""


def make_store(path: Path, episodes: int = 7, kind: str = "synthesis") -> EpisodeStore:
    """Episodes of 20-24 frames whose metadata names the object in each way a producer does."""
    with EpisodeStore.create(path, {"test": kind}, flush_every=3) as store:
        for i in range(episodes):
            ep = synthetic_episode(i, 20 + i % 5, kind)
            obj = OBJECTS[i % len(OBJECTS)]
            if obj is not None:
                ep = Episode(ep.kind, ep.arrays, {**ep.meta, "object": obj, "unit_id": i})
            store.append(ep, {"ok": True})
    return EpisodeStore.open(path)


@pytest.fixture(scope="module")
def exported(tmp_path_factory) -> tuple[EpisodeStore, Path]:
    root = tmp_path_factory.mktemp("lerobot")
    store = make_store(root / "store")
    export_lerobot(store, root / "out")
    return store, root / "out"


def _data(out: Path):
    return pa.concat_tables([pq.read_table(p) for p in sorted((out / "data").glob("*/*.parquet"))])


def _episodes(out: Path):
    return pa.concat_tables([pq.read_table(p) for p in sorted((out / "meta/episodes").glob("*/*.parquet"))])


def _store_values(store: EpisodeStore, key: str) -> np.ndarray:
    """What a feature must hold for the whole store, built from the schema arrays directly."""
    eps = [store.episode(i) for i in range(store.num_episodes)]
    parts = {"observation.state": ("a_hand", "wrist_rot6d", "wrist_pos"),
             "action": ("a_hand_plan", "wrist_rot6d_plan", "wrist_pos_plan"),
             "observation.tactile": ("tactile",), "observation.force": ("force",),
             "observation.environment_state": ("obj_pose",)}[key]
    return np.concatenate([np.concatenate([e[p].astype(np.float32) for p in parts], axis=-1) for e in eps])


def test_layout_and_info_follow_lerobot_v3(exported) -> None:
    store, out = exported
    assert (out / "data/chunk-000/file-000.parquet").is_file()
    assert (out / "meta/episodes/chunk-000/file-000.parquet").is_file()
    assert (out / "meta/tasks.parquet").is_file() and (out / "meta/stats.json").is_file()
    assert not out.with_name(out.name + ".partial").exists()
    info = json.loads((out / "meta/info.json").read_text())
    assert info["codebase_version"] == CODEBASE_VERSION == "v3.0"
    assert info["fps"] == 30
    assert info["total_episodes"] == store.num_episodes and info["total_frames"] == store.num_frames
    assert info["total_tasks"] == store.num_episodes  # every synthetic target differs
    assert info["splits"] == {"train": f"0:{store.num_episodes}"}
    assert info["data_path"] == "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
    assert info["video_path"] is None
    feats = info["features"]
    assert feats["observation.state"] == {"dtype": "float32", "shape": [25],
                                          "names": [*JOINT_NAMES, *(f"wrist_rot6d_{k}" for k in range(6)),
                                                    "wrist_x", "wrist_y", "wrist_z"]}
    assert feats["action"]["shape"] == [25]
    assert feats["observation.tactile"] == {"dtype": "float32", "shape": [4, 33, 4],
                                            "names": ["finger", "marker", "channel"]}
    assert feats["observation.force"]["names"] == ["index", "middle", "ring", "thumb"]
    assert feats["observation.environment_state"]["names"] == ["obj_x", "obj_y", "obj_yaw"]
    for key in ("timestamp", "frame_index", "episode_index", "index", "task_index"):
        assert feats[key]["shape"] == [1]
    assert feats["timestamp"]["dtype"] == "float32" and feats["index"]["dtype"] == "int64"
    assert "LeRobot" in (out / "README.md").read_text()


def test_frames_hold_the_store_values_with_lerobot_types(exported) -> None:
    store, out = exported
    table = _data(out)
    assert table.num_rows == store.num_frames
    assert table.schema.field("observation.state").type == pa.list_(pa.float32(), 25)
    assert table.schema.field("observation.tactile").type == pa.list_(pa.list_(pa.list_(pa.float32())))
    assert table.schema.field("timestamp").type == pa.float32()
    for key in ("observation.state", "action", "observation.tactile", "observation.force",
                "observation.environment_state"):
        got = np.asarray(table[key].to_pylist(), dtype=np.float32)
        np.testing.assert_array_equal(got, _store_values(store, key), err_msg=key)
    np.testing.assert_array_equal(table["index"].to_numpy(), np.arange(store.num_frames))
    episode = table["episode_index"].to_numpy()
    frame = table["frame_index"].to_numpy()
    for i in range(store.num_episodes):
        s, e = store.episode_bounds(i)
        assert (episode[s:e] == i).all()
        np.testing.assert_array_equal(frame[s:e], np.arange(e - s))
    np.testing.assert_allclose(table["timestamp"].to_numpy(), frame / 30.0, rtol=1e-6)


def test_episodes_give_boundaries_tasks_and_stats(exported) -> None:
    store, out = exported
    rows = _episodes(out).to_pylist()
    assert [r["episode_index"] for r in rows] == list(range(store.num_episodes))
    targets = store.episode_array("target")
    for i, r in enumerate(rows):
        s, e = store.episode_bounds(i)
        assert (r["dataset_from_index"], r["dataset_to_index"], r["length"]) == (s, e, e - s)
        assert (r["data/chunk_index"], r["data/file_index"]) == (0, 0)
        assert (r["meta/episodes/chunk_index"], r["meta/episodes/file_index"]) == (0, 0)
        assert r["dexmove/kind"] == "synthesis" and r["dexmove/unit_id"] == i
        assert r["tasks"] == [task_text(r["dexmove/object"] or None, targets[i])]
        force = _store_values(store, "observation.force")[s:e]
        np.testing.assert_allclose(r["stats/observation.force/mean"], force.mean(axis=0), rtol=1e-6)
        np.testing.assert_allclose(r["stats/observation.force/q50"], np.median(force, axis=0), rtol=1e-6)
        assert r["stats/observation.force/count"] == [e - s]
    assert [r["dexmove/object"] for r in rows[:3]] == ["book", "mouse", ""]
    assert rows[0]["tasks"][0].startswith("move the book to (")
    assert rows[2]["tasks"][0].startswith("move the object to (")


def test_stats_json_aggregates_every_frame(exported) -> None:
    store, out = exported
    stats = json.loads((out / "meta/stats.json").read_text())
    assert set(stats) == {f.key for f in FEATURES} | {"timestamp", "frame_index", "episode_index", "index",
                                                     "task_index"}
    for key in ("action", "observation.tactile", "observation.environment_state"):
        values = _store_values(store, key).astype(np.float64)
        flat = values.reshape(-1, values.shape[-1])  # LeRobot reduces every axis but the last
        st = stats[key]
        assert set(st) == {"min", "max", "mean", "std", "count", "q01", "q10", "q50", "q90", "q99"}
        np.testing.assert_allclose(st["mean"], flat.mean(axis=0), rtol=1e-6, atol=1e-9, err_msg=key)
        np.testing.assert_allclose(st["std"], flat.std(axis=0), rtol=1e-5, atol=1e-9, err_msg=key)
        np.testing.assert_array_equal(st["min"], flat.min(axis=0))
        np.testing.assert_array_equal(st["max"], flat.max(axis=0))
        assert st["count"] == [store.num_frames]
        assert np.all(np.asarray(st["q01"]) <= np.asarray(st["q99"]))
    assert len(stats["observation.tactile"]["mean"]) == 4  # per channel, as LeRobot computes it
    assert stats["index"]["max"] == [store.num_frames - 1]


def test_aggregated_quantiles_weight_episodes_by_frames() -> None:
    a, b = np.arange(10.0)[:, None], np.full((30, 1), 5.0)
    agg = aggregate_stats([feature_stats(a), feature_stats(b)])
    np.testing.assert_allclose(agg["q50"], (10 * np.median(a) + 30 * 5.0) / 40)
    np.testing.assert_allclose(agg["mean"], np.concatenate([a, b]).mean(axis=0))
    np.testing.assert_allclose(agg["std"], np.concatenate([a, b]).std(axis=0))
    assert agg["count"].tolist() == [40]
    assert [f"q{round(q * 100):02d}" for q in QUANTILES] == ["q01", "q10", "q50", "q90", "q99"]


def test_tasks_parquet_is_indexed_by_task_for_pandas(exported) -> None:
    pd = pytest.importorskip("pandas", reason="pandas is how LeRobot reads meta/tasks.parquet")
    store, out = exported
    tasks = pd.read_parquet(out / "meta/tasks.parquet")
    assert tasks.index.name == "task" and list(tasks.columns) == ["task_index"]
    rows = _episodes(out).to_pylist()
    for r in rows:  # LeRobot: tasks.loc[task].task_index and tasks.iloc[task_index].name
        idx = int(tasks.loc[r["tasks"][0]].task_index)
        assert tasks.iloc[idx].name == r["tasks"][0]
    data = _data(out)
    first = {r["episode_index"]: int(tasks.loc[r["tasks"][0]].task_index) for r in rows}
    assert all(first[e] == t for e, t in zip(data["episode_index"].to_pylist(), data["task_index"].to_pylist(),
                                             strict=True))


def test_hugging_face_datasets_load_it_as_lerobot_does(exported) -> None:
    datasets = pytest.importorskip("datasets", reason="Hugging Face datasets is not installed (the dev extra)")
    store, out = exported
    info = json.loads((out / "meta/info.json").read_text())
    feats = {}  # lerobot.datasets.utils.get_hf_features_from_features
    for key, ft in info["features"].items():
        shape = tuple(ft["shape"])
        if shape == (1,):
            feats[key] = datasets.Value(ft["dtype"])
        elif len(shape) == 1:
            feats[key] = datasets.Sequence(length=shape[0], feature=datasets.Value(ft["dtype"]))
        else:
            feats[key] = getattr(datasets, f"Array{len(shape)}D")(shape=shape, dtype=ft["dtype"])
    paths = [str(p) for p in sorted((out / "data").glob("*/*.parquet"))]
    ds = datasets.Dataset.from_parquet(paths, features=datasets.Features(feats)).with_format("numpy")
    assert len(ds) == store.num_frames
    row = ds[store.episode_bounds(3)[0] + 2]
    assert row["observation.tactile"].shape == (4, 33, 4) and row["observation.tactile"].dtype == np.float32
    np.testing.assert_array_equal(row["observation.tactile"], store.episode(3)["tactile"][2].astype(np.float32))
    assert int(row["episode_index"]) == 3 and int(row["frame_index"]) == 2
    np.testing.assert_array_equal(ds["action"], _store_values(store, "action"))
    episodes = datasets.Dataset.from_parquet(str(out / "meta/episodes/chunk-000/file-000.parquet"))
    assert episodes[4]["dataset_to_index"] == store.episode_bounds(4)[1]


def test_lerobot_dataset_class_loads_it(exported) -> None:
    lerobot_dataset = pytest.importorskip(
        "lerobot.datasets.lerobot_dataset",
        reason="lerobot is not installed (its releases that read v3.0 need torchvision, and 0.5+ Python >= 3.12)")
    store, out = exported
    ds = lerobot_dataset.LeRobotDataset("dexmove/export-test", root=out)
    assert len(ds) == store.num_frames and ds.num_episodes == store.num_episodes and ds.fps == 30
    s, _ = store.episode_bounds(1)
    item = ds[s + 1]
    np.testing.assert_array_equal(item["observation.tactile"].numpy(),
                                  store.episode(1)["tactile"][1].astype(np.float32))
    assert item["task"] == task_text("mouse", store.episode_array("target")[1])
    chunked = lerobot_dataset.LeRobotDataset("dexmove/export-test", root=out,
                                             delta_timestamps={"action": [0.0, 1 / 30, 2 / 30]})
    _, e = store.episode_bounds(0)
    assert chunked[e - 1]["action_is_pad"].tolist() == [False, True, True]


def test_small_files_split_episodes_without_splitting_one(tmp_path) -> None:
    store = make_store(tmp_path / "store", episodes=9)
    summary = export_lerobot(store, tmp_path / "out", data_file_mb=0.05)
    files = sorted((tmp_path / "out/data").glob("*/*.parquet"))
    assert summary.data_files == len(files) > 1
    for r in _episodes(tmp_path / "out").to_pylist():
        path = tmp_path / "out" / f"data/chunk-{r['data/chunk_index']:03d}/file-{r['data/file_index']:03d}.parquet"
        frames = pq.read_table(path, columns=["index", "episode_index"])
        mine = np.asarray(frames["index"])[np.asarray(frames["episode_index"]) == r["episode_index"]]
        np.testing.assert_array_equal(mine, np.arange(r["dataset_from_index"], r["dataset_to_index"]))
    assert _data(tmp_path / "out").num_rows == store.num_frames


def test_demonstrations_leave_out_the_commands(tmp_path) -> None:
    store = make_store(tmp_path / "store", episodes=3, kind="human_demo")
    summary = export_lerobot(store, tmp_path / "out")
    assert summary.features == ["observation.tactile", "observation.force", "observation.environment_state"]
    assert "human_demo episodes have no a_hand" in summary.left_out["observation.state"]
    assert "human_demo episodes have no a_hand_plan" in summary.left_out["action"]
    assert "action" not in json.loads((tmp_path / "out/meta/info.json").read_text())["features"]
    assert "action" not in _data(tmp_path / "out").column_names
    assert "`action` is not included" in (tmp_path / "out/README.md").read_text()


def test_refuses_a_non_empty_out_and_an_empty_store(tmp_path) -> None:
    store = make_store(tmp_path / "store", episodes=1)
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "x").write_text("x")
    with pytest.raises(ConfigError, match=r"busy: the export directory exists and is not empty"):
        export_lerobot(store, tmp_path / "busy")
    EpisodeStore.create(tmp_path / "empty").close()
    with pytest.raises(ConfigError, match=r"empty: the store has no episodes"):
        export_lerobot(tmp_path / "empty", tmp_path / "out")
    with pytest.raises(ConfigError, match=r"nowhere: no DexMove dataset here"):
        export_lerobot(tmp_path / "nowhere", tmp_path / "out")
    (tmp_path / "ok").mkdir()  # an empty directory is fine
    assert export_lerobot(store, tmp_path / "ok").episodes == 1


@pytest.mark.parametrize("obj, target, text", [
    ("book", (0.12, -0.05, math.radians(30)), "move the book to (0.120 m, -0.050 m, 30 deg)"),
    (None, (0.0, 0.0, 3 * math.pi), "move the object to (0.000 m, 0.000 m, 180 deg)"),
    ("mug", (-0.3, 0.25, -math.pi), "move the mug to (-0.300 m, 0.250 m, 180 deg)"),
    ("box", (0.1, 0.1, math.radians(-450)), "move the box to (0.100 m, 0.100 m, -90 deg)"),
])
def test_task_text(obj, target, text) -> None:
    assert task_text(obj, target) == text

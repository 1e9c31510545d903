"""Export an episode store as a LeRobot dataset, in the LeRobotDataset v3.0 on-disk format.

v3.0 is the format of every ``lerobot`` release since 0.4 (``CODEBASE_VERSION = "v3.0"``, the last
one that installs on Python 3.11 is 0.4.4 and the newest, for Python >= 3.12, reads the same); v2.1 (one
parquet file per episode, ``meta/episodes.jsonl``) is only read by older releases through a converter.
The writer needs ``pyarrow`` alone (the ``lerobot`` extra), not the ``lerobot`` package. Layout::

    OUT/
      data/chunk-000/file-000.parquet      frames of many episodes, one row per frame (<= 100 MB a file)
      meta/info.json                       fps, totals, path templates and the feature schema
      meta/stats.json                      per-feature min, max, mean, std, count, q01 ... q99
      meta/tasks.parquet                   the task strings (pandas index ``task``) and ``task_index``
      meta/episodes/chunk-000/file-000.parquet
                                           one row per episode: length, tasks, where its frames are
                                           (``data/chunk_index``, ``data/file_index``,
                                           ``dataset_from_index``, ``dataset_to_index``), its own
                                           ``stats/<feature>/<stat>`` and DexMove's ``dexmove/*``
      README.md                            a dataset card

The features (:data:`FEATURES`; DexMove's arrays are described in ``dexmove/data/schema.py``):

==============================  ===========  ==========================================================
key                             shape        from the store
==============================  ===========  ==========================================================
``observation.state``           (25,)        ``a_hand`` (16 rad), ``wrist_rot6d`` (6), ``wrist_pos``
                                             (3 m): the order of DexMove's hand vector (``HAND_DIM``)
``action``                      (25,)        the commands tracked: ``a_hand_plan``,
                                             ``wrist_rot6d_plan``, ``wrist_pos_plan``
``observation.tactile``         (4, 33, 4)   V: fingers x markers x (shear dir x, y, magnitude, normal)
``observation.force``           (4,)         G per finger, the sensor indentation (m)
``observation.environment_state``  (3,)      the object pose (x m, y m, yaw rad), LeRobot's key for the
                                             state of the world
``timestamp``, ``frame_index``,  (1,)        ``frame_index / fps``; the frame in its episode; the
``episode_index``, ``index``,                episode; the frame in the dataset; the episode's task
``task_index``
==============================  ===========  ==========================================================

All floats are float32 (the store's float16 tactile field converts exactly). A feature is written
only when every episode's kind provides its arrays (``schema.REQUIRED``): demonstrations have no
planned commands, so a store of ``sim_demo`` or ``human_demo`` episodes has no ``action``; the
summary lists what was left out and why. The store holds no camera images, so there are no videos
(``video_path`` is null).

**Statistics** follow ``lerobot.datasets.compute_stats``: for each episode, over its frames and every
axis but the last (a (T, 4, 33, 4) tactile field gives per-channel (4,) statistics, as LeRobot computes
them), population std; the dataset's ``stats.json`` aggregates the episodes as LeRobot's
``aggregate_stats`` does (exact min, max, mean and std; quantiles are the count-weighted mean of the
episodes' quantiles). The episodes' quantiles are exact (``numpy.quantile``) where LeRobot estimates
them from 5000-bin histograms.

**Tasks.** One string per episode from its target and object, e.g. ``"move the book to (0.120 m,
-0.050 m, 30 deg)"`` (:func:`task_text`; yaw wrapped to (-180, 180] deg); episodes that share a task
share its ``task_index``.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hardware.allegro import FINGERS, JOINT_NAMES
from hardware.errors import ConfigError
from hardware.geometry import wrap_angle
from hardware.optional import require
from hardware.tactile_layout import NUM_CHANNELS, NUM_MARKERS

from .schema import FRAME_HZ, HAND_DIM, NUM_FINGERS, REQUIRED
from .store import STEP_CHUNK_FRAMES, EpisodeStore, object_name

CODEBASE_VERSION = "v3.0"
"""The LeRobotDataset format version written (``info.json``'s ``codebase_version``)."""
CHUNKS_SIZE = 1000
"""Files per ``chunk-XXX`` folder (LeRobot's ``DEFAULT_CHUNK_SIZE``)."""
DATA_FILE_SIZE_MB = 100
"""A data file is closed once it would grow past this (LeRobot's ``DEFAULT_DATA_FILE_SIZE_IN_MB``)."""
VIDEO_FILE_SIZE_MB = 200
"""LeRobot's ``DEFAULT_VIDEO_FILE_SIZE_IN_MB``, recorded in ``info.json`` (there are no videos)."""
ROBOT_TYPE = "allegro_hand_franka"
"""``info.json``'s ``robot_type``: a 16-joint Allegro hand on a Franka arm."""
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
EPISODES_PATH = "meta/episodes/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)
"""Quantiles stored as ``q01 ... q99`` (LeRobot's ``DEFAULT_QUANTILES``)."""
STAT_KEYS = ("min", "max", "mean", "std", "count") + tuple(f"q{round(q * 100):02d}" for q in QUANTILES)

_WRIST_NAMES = tuple(f"wrist_rot6d_{k}" for k in range(6)) + ("wrist_x", "wrist_y", "wrist_z")


@dataclass(frozen=True)
class Feature:
    """One LeRobot feature: its key, shape and names (``info.json``) and the store arrays it joins
    along the last axis (each (T, ...), in this order)."""

    key: str
    sources: tuple[str, ...]
    shape: tuple[int, ...]
    names: tuple[str, ...]
    doc: str

    def values(self, arrays: Mapping[str, np.ndarray]) -> np.ndarray:
        """(T, *shape) float32 from the store's arrays."""
        parts = [np.asarray(arrays[s], dtype=np.float32) for s in self.sources]
        out = parts[0] if len(parts) == 1 else np.concatenate(parts, axis=-1)
        return out.reshape(out.shape[0], *self.shape)

    def info(self) -> dict[str, Any]:
        return {"dtype": "float32", "shape": list(self.shape), "names": list(self.names)}


FEATURES: tuple[Feature, ...] = (
    Feature("observation.state", ("a_hand", "wrist_rot6d", "wrist_pos"), (HAND_DIM,), JOINT_NAMES + _WRIST_NAMES,
            "measured hand joint angles (rad), wrist rotation (6-D) and position (m), table frame"),
    Feature("action", ("a_hand_plan", "wrist_rot6d_plan", "wrist_pos_plan"), (HAND_DIM,),
            JOINT_NAMES + _WRIST_NAMES, "the commanded hand joint angles, wrist rotation and position"),
    Feature("observation.tactile", ("tactile",), (NUM_FINGERS, NUM_MARKERS, NUM_CHANNELS),
            ("finger", "marker", "channel"),
            "tactile field V per finger (normalised to [-1, 1]): shear dir x, shear dir y, shear "
            "magnitude, normal"),
    Feature("observation.force", ("force",), (NUM_FINGERS,), FINGERS,
            "G: per-finger sensor indentation depth (m)"),
    Feature("observation.environment_state", ("obj_pose",), (3,), ("obj_x", "obj_y", "obj_yaw"),
            "object pose in the table frame (m, m, rad; yaw unwrapped along the episode)"),
)
"""Every feature the exporter can write (index columns aside)."""

INDEX_FEATURES: dict[str, dict[str, Any]] = {
    "timestamp": {"dtype": "float32", "shape": [1], "names": None},
    "frame_index": {"dtype": "int64", "shape": [1], "names": None},
    "episode_index": {"dtype": "int64", "shape": [1], "names": None},
    "index": {"dtype": "int64", "shape": [1], "names": None},
    "task_index": {"dtype": "int64", "shape": [1], "names": None},
}
"""LeRobot's ``DEFAULT_FEATURES``: the columns every frame has."""


@dataclass
class ExportSummary:
    """What :func:`export_lerobot` wrote."""

    out: Path
    episodes: int
    frames: int
    tasks: int
    features: list[str]
    left_out: dict[str, str] = field(default_factory=dict)
    """Feature key -> why it was not written."""
    data_files: int = 0
    seconds: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return {"out": str(self.out), "format": f"lerobot {CODEBASE_VERSION}", "episodes": self.episodes,
                "frames": self.frames, "tasks": self.tasks, "features": self.features,
                "left_out": self.left_out, "data_files": self.data_files, "seconds": round(self.seconds, 3)}


def task_text(obj: str | None, target: Sequence[float]) -> str:
    """The episode's task: ``"move the <object> to (x m, y m, yaw deg)"`` from its target (x, y, yaw)."""
    x, y, yaw = (float(v) for v in target)
    deg = math.degrees(float(wrap_angle(yaw)))
    deg = 180.0 if round(deg) == -180 else deg
    return f"move the {obj or 'object'} to ({x:.3f} m, {y:.3f} m, {deg:.0f} deg)"


def select_features(kinds: set[str]) -> tuple[list[Feature], dict[str, str]]:
    """The features every kind in ``kinds`` provides, and why each other one is left out."""
    keep, left_out = [], {}
    for feat in FEATURES:
        lacking = sorted(k for k in kinds if not set(feat.sources) <= set(REQUIRED[k]))
        if lacking:
            missing = sorted(set(feat.sources) - set(REQUIRED[lacking[0]]))
            left_out[feat.key] = f"{', '.join(lacking)} episodes have no {', '.join(missing)}"
        else:
            keep.append(feat)
    return keep, left_out


def feature_stats(values: np.ndarray) -> dict[str, np.ndarray]:
    """LeRobot's per-episode statistics of (T, ...) ``values``: over all axes but the last."""
    flat = np.asarray(values, dtype=np.float64).reshape(-1, values.shape[-1] if values.ndim > 1 else 1)
    stats = {"min": flat.min(axis=0), "max": flat.max(axis=0), "mean": flat.mean(axis=0),
             "std": flat.std(axis=0), "count": np.array([values.shape[0]], dtype=np.int64)}
    for key, q in zip(STAT_KEYS[5:], np.quantile(flat, QUANTILES, axis=0), strict=True):
        stats[key] = q
    return stats


def aggregate_stats(per_episode: Sequence[Mapping[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """One feature's dataset statistics from its episodes' (LeRobot's ``aggregate_feature_stats``)."""
    counts = np.array([float(s["count"][0]) for s in per_episode])[:, None]
    total = counts.sum()
    means = np.stack([s["mean"] for s in per_episode])
    mean = (means * counts).sum(axis=0) / total
    var = ((np.stack([s["std"] for s in per_episode]) ** 2 + (means - mean) ** 2) * counts).sum(axis=0) / total
    out = {"min": np.min([s["min"] for s in per_episode], axis=0),
           "max": np.max([s["max"] for s in per_episode], axis=0),
           "mean": mean, "std": np.sqrt(var), "count": np.array([int(total)], dtype=np.int64)}
    for key in STAT_KEYS[5:]:
        out[key] = (np.stack([s[key] for s in per_episode]) * counts).sum(axis=0) / total
    return out


def export_lerobot(source: str | Path | EpisodeStore, out: str | Path, fps: int = FRAME_HZ,
                   data_file_mb: float = DATA_FILE_SIZE_MB,
                   progress: Callable[[int, int], None] | None = None) -> ExportSummary:
    """Write the episodes of ``source`` (a store or its directory) as a LeRobot v3.0 dataset at ``out``.

    ``out`` must not exist or be an empty directory; the dataset is written to ``out.partial`` beside it
    and renamed when complete, so an interrupted export leaves no half dataset at ``out``. Data and
    episode files are closed at ``data_file_mb`` MB. ``progress(episodes_done, episodes_total)`` is
    called after each block of episodes."""
    pa = require("pyarrow", "the LeRobot export")
    pq = require("pyarrow.parquet", "the LeRobot export")
    t0 = time.perf_counter()
    store = source if isinstance(source, EpisodeStore) else EpisodeStore.open(source)
    out = Path(out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise ConfigError(f"{out}: the export directory exists and is not empty; choose another --out")
    if store.num_episodes == 0:
        raise ConfigError(f"{store.path}: the store has no episodes to export")
    if fps <= 0 or data_file_mb <= 0:
        raise ConfigError(f"fps and the file size must be > 0, got {fps} and {data_file_mb} MB")
    kinds = {store.kind(i) for i in range(store.num_episodes)}
    features, left_out = select_features(kinds)
    if not features:
        raise ConfigError(f"{store.path}: no LeRobot feature can be made from {sorted(kinds)} episodes")
    partial = out.with_name(out.name + ".partial")
    if partial.exists():
        shutil.rmtree(partial)
    data = _ChunkedParquet(pq, partial, DATA_PATH, data_file_mb * 1024**2)
    episodes = _ChunkedParquet(pq, partial, EPISODES_PATH, data_file_mb * 1024**2)
    tasks: dict[str, int] = {}
    per_feature: dict[str, list[dict[str, np.ndarray]]] = {}
    names = sorted({s for f in features for s in f.sources})
    targets, unit_ids = store.episode_array("target"), store.episode_array("unit_id")
    frames = 0
    try:
        for block in _blocks(store):
            start, end = store.episode_bounds(block[0])[0], store.episode_bounds(block[-1])[1]
            arrays = {n: store.step_slice(n, start, end) for n in names}
            rows = []
            for i in block:
                s, e = (b - start for b in store.episode_bounds(i))
                meta = store.meta(i)
                task = task_text(object_name(meta), targets[i])
                columns = {f.key: f.values({n: arrays[n][s:e] for n in f.sources}) for f in features}
                columns.update(_index_columns(e - s, i, frames, tasks.setdefault(task, len(tasks)), fps))
                stats = {k: feature_stats(v) for k, v in columns.items()}
                for k, v in stats.items():
                    per_feature.setdefault(k, []).append(v)
                chunk, file = data.write(pa.table({k: _arrow_column(pa, v) for k, v in columns.items()}))
                rows.append({"episode_index": i, "tasks": [task], "length": e - s,
                             "data/chunk_index": chunk, "data/file_index": file,
                             "dataset_from_index": frames, "dataset_to_index": frames + e - s,
                             **{f"stats/{k}/{st}": v[st] for k, v in stats.items() for st in STAT_KEYS},
                             "dexmove/kind": store.kind(i), "dexmove/object": object_name(meta) or "",
                             "dexmove/target": targets[i], "dexmove/unit_id": int(unit_ids[i])})
                frames += e - s
            episodes.write_rows(pa, rows)
            if progress is not None:
                progress(block[-1] + 1, store.num_episodes)
        data.close()
        episodes.close()
        _write_tasks(pa, pq, partial, tasks)
        info = {"codebase_version": CODEBASE_VERSION, "robot_type": ROBOT_TYPE,
                "total_episodes": store.num_episodes, "total_frames": frames, "total_tasks": len(tasks),
                "chunks_size": CHUNKS_SIZE, "data_files_size_in_mb": data_file_mb,
                "video_files_size_in_mb": VIDEO_FILE_SIZE_MB, "fps": int(fps),
                "splits": {"train": f"0:{store.num_episodes}"}, "data_path": DATA_PATH, "video_path": None,
                "features": {f.key: f.info() for f in features} | INDEX_FEATURES}
        _write_json(partial / "meta" / "info.json", info)
        _write_json(partial / "meta" / "stats.json",
                    {k: {st: v.tolist() for st, v in aggregate_stats(s).items()} for k, s in per_feature.items()})
        (partial / "README.md").write_text(dataset_card(store, features, left_out, info), encoding="utf-8")
    except BaseException:
        data.close()
        episodes.close()
        shutil.rmtree(partial, ignore_errors=True)
        raise
    if out.exists():
        out.rmdir()
    os.replace(partial, out)
    return ExportSummary(out, store.num_episodes, frames, len(tasks), [f.key for f in features], left_out,
                         data.files, time.perf_counter() - t0)


def dataset_card(store: EpisodeStore, features: Sequence[Feature], left_out: Mapping[str, str],
                 info: Mapping[str, Any]) -> str:
    """A Hugging Face dataset card (README.md) for the export."""
    rows = "\n".join(f"| `{f.key}` | {list(f.shape)} | {f.doc} |" for f in features)
    missing = "".join(f"\n- `{k}` is not included: {why}." for k, why in left_out.items())
    return (f"---\nlicense: bsd-3-clause\ntask_categories:\n- robotics\ntags:\n- LeRobot\n- tactile\n"
            f"- dexmove\nconfigs:\n- config_name: default\n  data_files: data/*/*.parquet\n---\n\n"
            f"# DexMove episodes in the LeRobot format\n\n"
            f"Exported by `dexmove data export` from the DexMove episode store `{store.path.name}`: "
            f"{info['total_episodes']} episodes, {info['total_frames']} frames at {info['fps']} Hz, "
            f"LeRobotDataset {CODEBASE_VERSION}. Positions are metres and angles radians in the table "
            f"frame (origin at the table-top centre, +z up).\n\n"
            f"| feature | shape | meaning |\n|---|---|---|\n{rows}\n{missing}\n")


# ---------------------------------------------------------------------------------------------- writing
class _ChunkedParquet:
    """Tables appended to ``chunk-XXX/file-XXX.parquet`` files (``template``) under ``root``, a new
    file started when the next table would take the current one past ``max_bytes`` (uncompressed
    Arrow size: LeRobot's limit is an estimate too); a table, e.g. one episode, never spans two files.
    ``chunks_size`` files per chunk folder."""

    def __init__(self, pq, root: Path, template: str, max_bytes: float):
        self.pq, self.root, self.template, self.max_bytes = pq, root, template, max_bytes
        self.files = 0
        self._writer = None
        self._bytes = 0
        self._chunk = self._file = 0

    def place(self, nbytes: int) -> tuple[int, int]:
        """(chunk_index, file_index) of the file the next table of ``nbytes`` goes to."""
        if self._writer is not None and self._bytes + nbytes > self.max_bytes:
            self.close()
            self._chunk, self._file = ((self._chunk + 1, 0) if self._file == CHUNKS_SIZE - 1
                                       else (self._chunk, self._file + 1))
            self._bytes = 0
        return self._chunk, self._file

    def write(self, table) -> tuple[int, int]:
        """Append ``table``; returns the (chunk_index, file_index) it went to."""
        where = self.place(table.nbytes)
        if self._writer is None:
            path = self.root / self.template.format(chunk_index=where[0], file_index=where[1])
            path.parent.mkdir(parents=True, exist_ok=True)
            self._writer = self.pq.ParquetWriter(path, table.schema, compression="snappy")
            self.files += 1
        self._writer.write_table(table)
        self._bytes += table.nbytes
        return where

    def write_rows(self, pa, rows: list[dict[str, Any]]) -> None:
        """Append episode rows, each told the file it lands in (``meta/episodes/chunk_index``, ...)."""
        probe = _episodes_table(pa, rows)
        chunk, file = self.place(probe.nbytes)
        for r in rows:
            r["meta/episodes/chunk_index"], r["meta/episodes/file_index"] = chunk, file
        self.write(_episodes_table(pa, rows))

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None


def _index_columns(n: int, episode: int, first: int, task_index: int, fps: int) -> dict[str, np.ndarray]:
    frame = np.arange(n, dtype=np.int64)
    return {"timestamp": (frame / fps).astype(np.float32), "frame_index": frame,
            "episode_index": np.full(n, episode, np.int64), "index": first + frame,
            "task_index": np.full(n, task_index, np.int64)}


def _arrow_column(pa, values: np.ndarray):
    """A column as Hugging Face ``datasets`` stores LeRobot's features: a scalar for shape (1,), a
    fixed-size list for (D,) (``Sequence(length=D)``) and nested lists for 2-D and more (``ArrayND``)."""
    values = np.ascontiguousarray(values)
    if values.ndim == 1:
        return pa.array(values)
    if values.ndim == 2:
        return pa.FixedSizeListArray.from_arrays(pa.array(values.reshape(-1)), values.shape[1])
    arr = pa.array(values.reshape(-1))
    for size in reversed(values.shape[1:]):
        count = len(arr) // size
        arr = pa.ListArray.from_arrays(pa.array(np.arange(count + 1, dtype=np.int32) * size), arr)
    return arr


def _episodes_table(pa, rows: list[dict[str, Any]]):
    arrays = {}
    for k in rows[0]:
        v = [r[k] for r in rows]
        if k.startswith("stats/") or k == "dexmove/target":
            dtype = pa.int64() if k.endswith("/count") else pa.float64()
            arrays[k] = pa.array([np.asarray(x).tolist() for x in v], type=pa.list_(dtype))
        elif k == "tasks":
            arrays[k] = pa.array(v, type=pa.list_(pa.string()))
        elif isinstance(v[0], str):
            arrays[k] = pa.array(v, type=pa.string())
        else:
            arrays[k] = pa.array(v, type=pa.int64())
    return pa.table(arrays)


def _write_tasks(pa, pq, root: Path, tasks: Mapping[str, int]) -> None:
    """``meta/tasks.parquet`` as ``pandas.DataFrame({"task_index": ...}, index=Index(tasks, name="task"))
    .to_parquet()`` writes it, pandas metadata included: LeRobot looks tasks up by that index."""
    table = pa.table({"task_index": pa.array(list(tasks.values()), pa.int64()),
                      "task": pa.array(list(tasks), pa.string())})
    pandas_meta = {
        "index_columns": ["task"],
        "column_indexes": [{"name": None, "field_name": None, "pandas_type": "unicode", "numpy_type": "object",
                            "metadata": {"encoding": "UTF-8"}}],
        "columns": [{"name": "task_index", "field_name": "task_index", "pandas_type": "int64",
                     "numpy_type": "int64", "metadata": None},
                    {"name": "task", "field_name": "task", "pandas_type": "unicode", "numpy_type": "object",
                     "metadata": None}],
        "creator": {"library": "pyarrow", "version": pa.__version__},
        "pandas_version": "2.2.0",
    }
    table = table.replace_schema_metadata({b"pandas": json.dumps(pandas_meta).encode()})
    pq.write_table(table, root / "meta" / "tasks.parquet")


def _write_json(path: Path, data: Any) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=4), encoding="utf-8")


def _blocks(store: EpisodeStore) -> Iterator[list[int]]:
    """Consecutive episodes in blocks of about one zarr chunk of frames, so each chunk is read once."""
    block: list[int] = []
    start = 0
    for i in range(store.num_episodes):
        s, e = store.episode_bounds(i)
        if not block:
            start = s
        block.append(i)
        if e - start >= STEP_CHUNK_FRAMES:
            yield block
            block = []
    if block:
        yield block

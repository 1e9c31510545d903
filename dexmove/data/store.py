"""The episode store: a chunked, compressed, appendable zarr group, crash-safe and resumable.

Layout (zarr v3 directory store)::

    DIR/
      zarr.json                 root attributes: schema version, producer config and its hash
      steps/<name>              step-arrays of every episode concatenated along axis 0 (time)
      episodes/<name>           episode-arrays, axis 0 = episode
      episodes/ends             (E,) int64: end frame (exclusive) of each episode in steps/
      episodes.jsonl            one JSON line per committed episode: kind, seed, object, versions, ...
      units.jsonl               one JSON line per finished work unit (accepted or not) and its stats

**Commit protocol.** Episodes are buffered in memory and flushed together (``flush_every``). A flush
writes the arrays, then ``episodes/ends``, then appends to ``episodes.jsonl`` and ``units.jsonl`` and
fsyncs them. An episode exists once its line is in ``episodes.jsonl``; on open, anything written past
the last committed episode (a crash in the middle of a flush) is ignored and overwritten by the next
flush. Killing the process therefore loses at most the episodes still in the buffer, and a resumed
producer redoes exactly the work units missing from ``units.jsonl``.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import zarr

from hardware.errors import ConfigError

from .schema import ALL_ARRAYS, EPISODE_ARRAYS, EPISODE_KINDS, REQUIRED, SCHEMA_VERSION, STEP_ARRAYS

STEP_CHUNK_FRAMES = 4096
EPISODE_CHUNK = 1024


def config_hash(config: Mapping[str, Any]) -> str:
    """A short, stable hash of a JSON-serialisable producer config."""
    text = json.dumps(config, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def object_name(meta: Mapping[str, Any]) -> str | None:
    """The object an episode moved, from its ``episodes.jsonl`` line: synthesis stores the object's
    parameters (a mapping with ``name``), demonstrations and rollouts only its name; None if absent."""
    obj = meta.get("object")
    if isinstance(obj, Mapping):
        obj = obj.get("name")
    return str(obj) if obj not in (None, "") else None


@dataclass
class Episode:
    """One episode to store: ``arrays`` maps schema names to values (step-arrays (T, ...), episode-arrays
    without the episode axis); ``meta`` is free-form JSON (object parameters, seed, versions...)."""

    kind: str
    arrays: dict[str, np.ndarray]
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def num_frames(self) -> int:
        for a in STEP_ARRAYS:
            if a.name in self.arrays:
                return int(np.asarray(self.arrays[a.name]).shape[0])
        raise ValueError("episode has no step-arrays")

    def validated(self, where: str) -> dict[str, np.ndarray]:
        """All schema arrays, checked and coerced; absent optional ones are zeros."""
        if self.kind not in EPISODE_KINDS:
            raise ValueError(f"{where}: unknown episode kind {self.kind!r}; known: {list(EPISODE_KINDS)}")
        unknown = sorted(set(self.arrays) - set(ALL_ARRAYS))
        if unknown:
            raise ValueError(f"{where}: arrays not in the schema: {unknown}; known: {sorted(ALL_ARRAYS)}")
        missing = [n for n in REQUIRED[self.kind] if n not in self.arrays]
        if missing:
            raise ValueError(f"{where}: a {self.kind!r} episode must provide {missing}")
        t = self.num_frames
        if t < 1:
            raise ValueError(f"{where}: episode has no frames")
        out: dict[str, np.ndarray] = {}
        for spec in STEP_ARRAYS + EPISODE_ARRAYS:
            if spec.name in self.arrays:
                arr = spec.check(self.arrays[spec.name], where)
                if spec.per == "step" and arr.shape[0] != t:
                    raise ValueError(f"{where}: array {spec.name!r} has {arr.shape[0]} frames, others have {t}")
            else:
                shape = (t, *spec.shape) if spec.per == "step" else spec.shape
                arr = np.zeros(shape, dtype=spec.dtype)
            out[spec.name] = arr
        return out


class EpisodeStore:
    """Append episodes to, and read them from, a dataset directory. Use :meth:`create` or :meth:`open`."""

    def __init__(self, path: Path, root, mode: str, flush_every: int):
        self.path = Path(path)
        self._root = root
        self._mode = mode
        self.flush_every = max(1, int(flush_every))
        repair = mode != "r"
        self._meta = _read_jsonl(self.path / "episodes.jsonl", repair)
        self._units = _read_jsonl(self.path / "units.jsonl", repair)
        ends = np.asarray(root["episodes/ends"][: len(self._meta)], dtype=np.int64)
        if len(ends) < len(self._meta):
            # jsonl has a line whose arrays never made it: cannot happen with the commit order above
            raise ConfigError(f"{self.path}: episodes.jsonl lists {len(self._meta)} episodes but "
                              f"episodes/ends has {len(ends)}; the store is corrupt")
        self._ends = ends
        self._pending: list[tuple[dict[str, np.ndarray], dict]] = []
        self._pending_units: list[dict] = []
        self._present: dict[str, bool] = {}

    # ------------------------------------------------------------------ lifecycle
    @classmethod
    def create(cls, path: str | Path, config: Mapping[str, Any] | None = None, flush_every: int = 16,
               exist_ok: bool = False) -> EpisodeStore:
        """A new store at ``path`` for a producer with ``config`` (stored with its hash). With
        ``exist_ok`` an existing store with the same config hash is opened for appending instead; a
        different hash is a ConfigError (resuming with other settings would mix datasets)."""

        path = Path(path)
        cfg = dict(config or {})
        if (path / "zarr.json").exists():
            if not exist_ok:
                raise ConfigError(f"{path}: a dataset already exists here; pass --resume to continue it "
                                  f"or choose another --out")
            store = cls.open(path, mode="a", flush_every=flush_every)
            have = store.attrs.get("config_hash")
            if have != config_hash(cfg):
                raise ConfigError(f"{path}: the existing dataset was made with another configuration "
                                  f"(hash {have}, now {config_hash(cfg)}); resume with the same settings "
                                  f"or choose another --out")
            return store
        if path.exists() and any(path.iterdir()):
            raise ConfigError(f"{path}: directory is not empty and holds no DexMove dataset")
        path.mkdir(parents=True, exist_ok=True)
        root = zarr.open_group(str(path), mode="w")
        root.attrs.update({"format": "dexmove-episodes", "schema_version": SCHEMA_VERSION, "config": cfg,
                           "config_hash": config_hash(cfg)})
        steps = root.create_group("steps")
        eps = root.create_group("episodes")
        for spec in STEP_ARRAYS:
            steps.create_array(spec.name, shape=(0, *spec.shape), chunks=(STEP_CHUNK_FRAMES, *spec.shape),
                               dtype=spec.dtype, fill_value=0)
        for spec in EPISODE_ARRAYS:
            eps.create_array(spec.name, shape=(0, *spec.shape), chunks=(EPISODE_CHUNK, *spec.shape),
                             dtype=spec.dtype, fill_value=0)
        eps.create_array("ends", shape=(0,), chunks=(EPISODE_CHUNK,), dtype="int64", fill_value=0)
        for name in ("episodes.jsonl", "units.jsonl"):
            (path / name).touch()
        return cls(path, root, "a", flush_every)

    @classmethod
    def open(cls, path: str | Path, mode: str = "r", flush_every: int = 16) -> EpisodeStore:
        """An existing store, read-only (``"r"``) or for appending (``"a"``)."""

        path = Path(path)
        if not (path / "zarr.json").exists():
            raise ConfigError(f"{path}: no DexMove dataset here (no zarr.json); make one with `dexmove synth` "
                              f"or `dexmove record demo`")
        root = zarr.open_group(str(path), mode="r" if mode == "r" else "r+")
        if root.attrs.get("format") != "dexmove-episodes":
            raise ConfigError(f"{path}: not a DexMove episode store (format={root.attrs.get('format')!r})")
        if root.attrs.get("schema_version") != SCHEMA_VERSION:
            raise ConfigError(f"{path}: schema version {root.attrs.get('schema_version')}, this DexMove reads "
                              f"version {SCHEMA_VERSION}")
        return cls(path, root, mode, flush_every)

    def close(self) -> None:
        """Flush what is buffered."""
        if self._mode != "r":
            self.flush()

    def __enter__(self) -> EpisodeStore:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------ writing
    def append(self, episode: Episode, unit_stats: Mapping[str, Any] | None = None) -> int:
        """Buffer one episode (validated now); returns its index. ``unit_stats`` marks its work unit done."""
        if self._mode == "r":
            raise ConfigError(f"{self.path}: store opened read-only")
        index = self.num_episodes + len(self._pending)
        arrays = episode.validated(f"{self.path} episode {index}")
        meta = {"kind": episode.kind, "num_frames": episode.num_frames, **episode.meta}
        self._pending.append((arrays, json.loads(json.dumps(meta, default=_json_default))))
        if unit_stats is not None:
            self._pending_units.append({"unit_id": int(arrays["unit_id"]), "accepted": True, **unit_stats})
        if len(self._pending) >= self.flush_every:
            self.flush()
        return index

    def mark_unit(self, unit_id: int, accepted: bool, stats: Mapping[str, Any] | None = None) -> None:
        """Record a finished work unit that produced no episode (rejected at some stage)."""
        self._pending_units.append({"unit_id": int(unit_id), "accepted": bool(accepted), **(stats or {})})
        if len(self._pending_units) >= 4 * self.flush_every:
            self.flush()

    def flush(self) -> None:
        """Commit everything buffered (see the module docstring for the order of writes)."""
        if self._mode == "r" or (not self._pending and not self._pending_units):
            return
        if self._pending:
            start_frame = int(self._ends[-1]) if len(self._ends) else 0
            n0 = self.num_episodes
            lengths = [int(a[STEP_ARRAYS[0].name].shape[0]) for a, _ in self._pending]
            total = start_frame + sum(lengths)
            absent = [spec.name for spec in STEP_ARRAYS + EPISODE_ARRAYS if not self.has_array(spec.name)]
            for name in absent:  # a store older than the array: checked before anything is written
                if any(a[name].any() for a, _ in self._pending):
                    raise ConfigError(f"{self.path}: this store predates array {name!r} and cannot hold "
                                      "episodes that carry it (labelled 'relabel' episodes, camera clouds); "
                                      "record them into a new store")
            for spec in STEP_ARRAYS:
                if spec.name in absent:
                    continue
                block = np.concatenate([a[spec.name] for a, _ in self._pending], axis=0)
                arr = self._root[f"steps/{spec.name}"]
                arr.resize((total, *spec.shape))
                arr[start_frame:total] = block
            for spec in EPISODE_ARRAYS:
                if spec.name in absent:
                    continue
                arr = self._root[f"episodes/{spec.name}"]
                block = np.stack([a[spec.name] for a, _ in self._pending], axis=0)
                arr.resize((n0 + len(self._pending), *spec.shape))
                arr[n0:] = block
            ends = start_frame + np.cumsum(lengths)
            ends_arr = self._root["episodes/ends"]
            ends_arr.resize((n0 + len(self._pending),))
            ends_arr[n0:] = ends
            metas = [m for _, m in self._pending]
            _append_jsonl(self.path / "episodes.jsonl", metas)
            self._meta.extend(metas)
            self._ends = np.concatenate([self._ends, ends]).astype(np.int64)
            self._pending.clear()
        if self._pending_units:
            _append_jsonl(self.path / "units.jsonl", self._pending_units)
            self._units.extend(self._pending_units)
            self._pending_units.clear()

    # ------------------------------------------------------------------ reading
    def has_array(self, name: str) -> bool:
        """Whether the store holds array ``name`` (stores made before the ``*_label`` arrays or
        ``point_cloud_camera`` lack them)."""
        spec = _spec(name)
        key = ("steps/" if spec.per == "step" else "episodes/") + name
        if key not in self._present:
            try:
                self._root[key]
                self._present[key] = True
            except KeyError:
                self._present[key] = False
        return self._present[key]

    @property
    def attrs(self) -> dict:
        return dict(self._root.attrs)

    @property
    def num_episodes(self) -> int:
        """Committed episodes."""
        return len(self._meta)

    @property
    def num_frames(self) -> int:
        return int(self._ends[-1]) if len(self._ends) else 0

    @property
    def episode_ends(self) -> np.ndarray:
        """(E,) end frame (exclusive) of each committed episode."""
        return self._ends.copy()

    def episode_bounds(self, index: int) -> tuple[int, int]:
        self._check_index(index)
        start = int(self._ends[index - 1]) if index > 0 else 0
        return start, int(self._ends[index])

    def meta(self, index: int) -> dict:
        self._check_index(index)
        return dict(self._meta[index])

    def kind(self, index: int) -> str:
        """Episode kind of episode ``index`` (no copy of its meta)."""
        self._check_index(index)
        return str(self._meta[index].get("kind", ""))

    @property
    def metas(self) -> list[dict]:
        return [dict(m) for m in self._meta]

    @property
    def units(self) -> list[dict]:
        """Every committed unit record (accepted or not), in commit order."""
        return [dict(u) for u in self._units]

    def done_units(self) -> set[int]:
        """Work units already finished: those logged in units.jsonl and those of committed episodes."""
        done = {int(u["unit_id"]) for u in self._units}
        done.update(int(u) for u in self.episode_array("unit_id"))
        return done

    def episode(self, index: int, names: Iterable[str] | None = None) -> dict[str, np.ndarray]:
        """The arrays of one episode (step-arrays (T, ...), episode-arrays without the episode axis)."""
        start, end = self.episode_bounds(index)
        out = {}
        for name in names or ALL_ARRAYS:
            spec = _spec(name)
            if not self.has_array(name):
                out[name] = np.zeros((end - start, *spec.shape) if spec.per == "step" else spec.shape, spec.dtype)
            elif spec.per == "step":
                out[name] = np.asarray(self._root[f"steps/{name}"][start:end])
            else:
                out[name] = np.asarray(self._root[f"episodes/{name}"][index])
        return out

    def step_slice(self, name: str, start: int, end: int) -> np.ndarray:
        """Frames ``[start, end)`` of a step-array across episodes (reads only the chunks needed)."""
        if _spec(name).per != "step":
            raise ValueError(f"{name!r} is an episode-array, not a step-array")
        end = min(end, self.num_frames)
        if not self.has_array(name):
            spec = _spec(name)
            return np.zeros((max(0, end - start), *spec.shape), spec.dtype)
        return np.asarray(self._root[f"steps/{name}"][start:end])

    def episode_array(self, name: str) -> np.ndarray:
        """An episode-array for all committed episodes, (E, ...)."""
        if _spec(name).per != "episode":
            raise ValueError(f"{name!r} is a step-array, not an episode-array")
        if not self.has_array(name):
            spec = _spec(name)
            return np.zeros((self.num_episodes, *spec.shape), spec.dtype)
        return np.asarray(self._root[f"episodes/{name}"][: self.num_episodes])

    def size_bytes(self) -> int:
        return sum(f.stat().st_size for f in self.path.rglob("*") if f.is_file())

    def _check_index(self, index: int) -> None:
        if not 0 <= index < self.num_episodes:
            raise IndexError(f"{self.path}: episode {index} out of range; the store has {self.num_episodes}")


def _spec(name: str):
    if name not in ALL_ARRAYS:
        raise KeyError(f"unknown array {name!r}; the schema has {sorted(ALL_ARRAYS)}")
    return ALL_ARRAYS[name]


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


def _append_jsonl(path: Path, records: list[dict]) -> None:
    text = "".join(json.dumps(r, default=_json_default) + "\n" for r in records)
    with open(path, "a", encoding="utf-8") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())


def _read_jsonl(path: Path, repair: bool = False) -> list[dict]:
    """Complete lines only: a line cut short by a crash (no newline, bad JSON) is dropped, and with
    ``repair`` cut from the file so that the next append starts on a clean line."""
    if not path.exists():
        return []
    out = []
    good_bytes = 0
    with open(path, "rb") as f:
        for raw in f:
            if not raw.endswith(b"\n"):
                break
            try:
                out.append(json.loads(raw.decode("utf-8")))
            except (json.JSONDecodeError, UnicodeDecodeError):
                break
            good_bytes += len(raw)
    if repair and path.stat().st_size != good_bytes:
        with open(path, "r+b") as f:
            f.truncate(good_bytes)
    return out

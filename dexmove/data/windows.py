"""Streaming mini-batches of (history, future) windows, or of whole episodes, from episode stores.

The reader never loads a store whole. It cuts the selected episodes into *blocks*: runs of consecutive
episodes of at most ``block_frames`` frames, each read with one contiguous slice per array
(``EpisodeStore.step_slice``; episode-arrays with one slice of ``episodes/<name>``). A shuffle buffer
holds references to up to ``shuffle_buffer`` samples from the blocks loaded so far; each batch draws
``batch_size`` of them at random, and a block is released once none of its samples is left in the
buffer. Memory is therefore bounded by the buffer's blocks, not the dataset. Block order is reshuffled
every epoch; everything is seeded (``seed``, the epoch, the rank).

**Windows** (``WindowSpec.t_p > 0``): the sample at frame t of an episode of T frames (t = 0 .. T-2, so
at least one real future frame) has

* ``hist.<name>`` (T_p, ...): frames t-T_p+1 .. t, padded at the episode start by repeating frame 0;
  ``hist_mask`` (T_p,) bool, True for real frames;
* ``fut.<name>`` (T_f, ...): frames t+1 .. t+T_f, padded at the end by repeating the last frame;
  ``fut_mask`` (T_f,) bool;
* ``ep.<name>``: the episode's episode-arrays.

**Expert labels** (``WindowSpec.labels``, DAgger): in episodes of kind ``relabel`` only the frames
where the expert was asked (``has_label``) are samples, and for each pair ``(array, label)`` the
sample's ``fut.<array>`` is the expert's plan ``<label>`` stored at that frame instead of the frames
that followed (what the learned policy did); its ``fut_mask`` is all True.

**Episodes** (``t_p == 0``): one sample per episode, ``ep.<name>`` only.

**Splits.** Per store, the last ``val_fraction`` of the selected episodes (at least one when there are
two or more) is the validation split, the rest the training split. Under DDP each rank reads every
``world_size``-th block.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import zarr

from hardware.errors import ConfigError

from .schema import ALL_ARRAYS, EPISODE_KINDS, LABEL_HORIZON, LABEL_NAMES
from .store import EpisodeStore

Batch = dict[str, np.ndarray]


@dataclass(frozen=True)
class WindowSpec:
    """What a network reads: window lengths, arrays and accepted episode kinds."""

    t_p: int
    t_f: int
    step_arrays: tuple[str, ...]
    episode_arrays: tuple[str, ...]
    kinds: tuple[str, ...] = EPISODE_KINDS
    labels: tuple[tuple[str, str], ...] = ()
    """(step array, label array) pairs: in ``relabel`` episodes ``fut.<array>`` is the label (module doc)."""

    def __post_init__(self) -> None:
        for fut_name, lab in self.labels:
            if fut_name not in self.step_arrays or lab not in LABEL_NAMES:
                raise ConfigError(f"WindowSpec: label pair ({fut_name!r}, {lab!r}) needs a step array of the "
                                  f"spec and one of the label arrays {sorted(LABEL_NAMES)}")
        if self.labels and self.t_f != LABEL_HORIZON:
            raise ConfigError(f"WindowSpec: expert labels cover {LABEL_HORIZON} frames; t_f={self.t_f}")
        for name in self.step_arrays + self.episode_arrays:
            if name not in ALL_ARRAYS:
                raise ConfigError(f"WindowSpec: unknown array {name!r}; the schema has {sorted(ALL_ARRAYS)}")
        if self.t_p < 0 or self.t_f < 0 or (self.t_p == 0) != (not self.step_arrays):
            raise ConfigError(f"WindowSpec: t_p={self.t_p}, t_f={self.t_f} with step arrays {self.step_arrays}: "
                              f"windows need t_p >= 1 and step arrays, episode samples t_p = 0 and none")


@dataclass
class _Block:
    store: int
    episodes: np.ndarray  # episode indices in the store
    start: int  # first frame (store frame index)
    end: int


class WindowReader:
    """Seeded, streaming batches from one or more stores (see the module docstring)."""

    def __init__(self, stores: list[str | Path | EpisodeStore], spec: WindowSpec, batch_size: int,
                 split: Literal["train", "val", "all"] = "train", val_fraction: float = 0.1, seed: int = 0,
                 block_frames: int = 4096, shuffle_buffer: int = 8192, rank: int = 0, world_size: int = 1):
        if batch_size < 1:
            raise ConfigError(f"batch_size must be >= 1, got {batch_size}")
        self.spec, self.batch_size, self.seed = spec, batch_size, seed
        self.shuffle_buffer = max(shuffle_buffer, batch_size)
        self.stores = [s if isinstance(s, EpisodeStore) else EpisodeStore.open(s) for s in stores]
        self._ep_groups = [_open_group(s.path) for s in self.stores]
        self.blocks: list[_Block] = []
        self.num_episodes = 0
        for si, store in enumerate(self.stores):
            sel = [i for i, m in enumerate(store.metas) if m.get("kind") in spec.kinds
                   and (not spec.step_arrays or int(m.get("num_frames", 2)) >= 2)]
            n_val = 0 if len(sel) < 2 or val_fraction <= 0 else max(1, int(math.ceil(val_fraction * len(sel))))
            chosen = {"train": sel[: len(sel) - n_val], "val": sel[len(sel) - n_val:], "all": sel}[split]
            self.num_episodes += len(chosen)
            blocks = self._cut(si, store, chosen, block_frames)
            if world_size > 1 and len(blocks) < 4 * world_size:  # small store: smaller blocks for every rank
                frames = sum(b.end - b.start for b in blocks)
                blocks = self._cut(si, store, chosen, max(1, frames // (4 * world_size)))
            self.blocks += blocks
        self.blocks = self.blocks[rank::world_size]
        if not self.blocks:
            raise ConfigError(f"no {split} episodes of kind {list(spec.kinds)} in "
                              f"{[str(s.path) for s in self.stores]} (val_fraction={val_fraction}, "
                              f"rank {rank}/{world_size})")

    def _cut(self, si: int, store: EpisodeStore, chosen: list[int], block_frames: int) -> list[_Block]:
        blocks, run = [], []
        ends = store.episode_ends
        per_block_eps = max(1, block_frames // 8)

        def close():
            if run:
                s, _ = store.episode_bounds(run[0])
                blocks.append(_Block(si, np.asarray(run), s, int(ends[run[-1]])))
                run.clear()

        for i in chosen:
            if run and (i != run[-1] + 1 or ends[i] - store.episode_bounds(run[0])[0] > block_frames
                        or (not self.spec.step_arrays and len(run) >= per_block_eps)):
                close()
            run.append(i)
        close()
        return blocks

    # ------------------------------------------------------------------ loading
    def _load(self, block: _Block) -> dict:
        store = self.stores[block.store]
        e0, e1 = int(block.episodes[0]), int(block.episodes[-1]) + 1
        data = {"ep": {n: np.asarray(self._ep_groups[block.store][f"episodes/{n}"][e0:e1])
                       for n in self.spec.episode_arrays}}
        if not self.spec.step_arrays:
            data["samples"] = np.arange(e1 - e0)
            return data
        data["steps"] = {n: store.step_slice(n, block.start, block.end) for n in self.spec.step_arrays}
        ends = store.episode_ends
        starts = np.concatenate([[0], ends[:-1]])
        ep_start = np.empty(block.end - block.start, np.int64)
        ep_end = np.empty_like(ep_start)
        ep_of = np.empty_like(ep_start)
        for k, i in enumerate(range(e0, e1)):
            s, e = int(starts[i]) - block.start, int(ends[i]) - block.start
            ep_start[s:e], ep_end[s:e], ep_of[s:e] = s, e, k
        data.update(ep_start=ep_start, ep_end=ep_end, ep_of=ep_of)
        ok = np.arange(len(ep_start)) < ep_end - 1
        relabel = np.array([store.kind(i) == "relabel" for i in range(e0, e1)]) if self.spec.labels \
            else np.zeros(e1 - e0, bool)
        if relabel.any():
            labelled = relabel[ep_of]
            has = store.step_slice("has_label", block.start, block.end).astype(bool)
            ok = np.where(labelled, has, ok)
            data["labelled"] = labelled
            data["labels"] = {lab: store.step_slice(lab, block.start, block.end) for _, lab in self.spec.labels}
        data["samples"] = np.nonzero(ok)[0]
        return data

    def _assemble(self, data: dict, frames: np.ndarray) -> Batch:
        spec = self.spec
        if not spec.step_arrays:
            return {f"ep.{n}": v[frames] for n, v in data["ep"].items()}
        s, e = data["ep_start"][frames, None], data["ep_end"][frames, None]
        hist = frames[:, None] - spec.t_p + 1 + np.arange(spec.t_p)
        fut = frames[:, None] + 1 + np.arange(spec.t_f)
        out: Batch = {"hist_mask": hist >= s, "fut_mask": fut < e}
        hist, fut = np.maximum(hist, s), np.minimum(fut, e - 1)
        for n, arr in data["steps"].items():
            out[f"hist.{n}"] = arr[hist]
            out[f"fut.{n}"] = arr[fut]
        for n, v in data["ep"].items():
            out[f"ep.{n}"] = v[data["ep_of"][frames]]
        if "labelled" in data:
            lab = data["labelled"][frames]
            for fut_name, lab_name in spec.labels:
                out[f"fut.{fut_name}"][lab] = data["labels"][lab_name][frames[lab]]
            out["fut_mask"][lab] = True
        return out

    # ------------------------------------------------------------------ iteration
    def batches(self, epochs: int | None = None, start_epoch: int = 0) -> Iterator[Batch]:
        """Shuffled batches, forever (``epochs=None``) or for ``epochs`` passes; the last batch of the
        last pass may be smaller."""
        loaded: dict[int, dict] = {}
        buf_b = np.zeros(0, np.int64)
        buf_f = np.zeros(0, np.int64)
        epoch = start_epoch
        while epochs is None or epoch < start_epoch + epochs:
            rng = np.random.default_rng([self.seed, epoch])
            order = rng.permutation(len(self.blocks))
            pos = 0
            uid_base = epoch * len(self.blocks)
            while pos < len(order) or len(buf_b):
                while len(buf_b) < self.shuffle_buffer and pos < len(order):
                    uid = uid_base + pos
                    loaded[uid] = self._load(self.blocks[order[pos]])
                    samples = loaded[uid]["samples"]
                    buf_b = np.concatenate([buf_b, np.full(len(samples), uid)])
                    buf_f = np.concatenate([buf_f, samples])
                    pos += 1
                last_pass = epochs is not None and epoch == start_epoch + epochs - 1
                if len(buf_b) < self.batch_size and pos >= len(order) and not last_pass:
                    break  # carry the remainder into the next epoch's buffer
                take = rng.choice(len(buf_b), size=min(self.batch_size, len(buf_b)), replace=False)
                yield self._gather(loaded, buf_b[take], buf_f[take], rng)
                keep = np.ones(len(buf_b), bool)
                keep[take] = False
                buf_b, buf_f = buf_b[keep], buf_f[keep]
                live = set(np.unique(buf_b).tolist())
                for uid in [u for u in loaded if u not in live and u < uid_base + pos]:
                    del loaded[uid]
            epoch += 1

    def _gather(self, loaded: dict, blocks: np.ndarray, frames: np.ndarray, rng) -> Batch:
        parts = [self._assemble(loaded[int(u)], frames[blocks == u]) for u in np.unique(blocks)]
        out = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
        perm = rng.permutation(len(frames))
        return {k: v[perm] for k, v in out.items()}

    def fixed_batches(self, n: int) -> list[Batch]:
        """``n`` batches drawn with the reader's seed: the same every call (validation)."""
        out = []
        for b in self.batches(epochs=max(1, n)):
            out.append(b)
            if len(out) >= n:
                break
        return out


def _open_group(path: Path):

    return zarr.open_group(str(path), mode="r")

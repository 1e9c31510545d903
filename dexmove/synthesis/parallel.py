"""Running work units and writing the dataset: serial, local processes or Ray, identical results.

:func:`synthesize` walks unit ids 0, 1, 2, ... (skipping those the store already has), hands them to
a backend and commits results **in unit order**: results that arrive early wait in a buffer, so the
store's content does not depend on the backend or the number of workers. It stops exactly at
``episodes`` accepted episodes: the last unit contributes only as many as are still needed. After each
unit the store is flushed, so killing the process loses only the units in flight, and ``--resume``
redoes exactly those.

Backends (:data:`BACKENDS`) keep a bounded window of units in flight (``2 x workers``):

* ``serial``: in this process.
* ``local``: ``concurrent.futures.ProcessPoolExecutor`` with ``workers`` processes.
* ``ray``: ``ray.remote`` tasks on a Ray cluster (``ray_address`` ``auto`` or ``host:port``; without
  one, a local single-node cluster with ``workers`` CPUs is started here and shut down at the end);
  Ray schedules them, this loop only consumes results in order. (Ray 2.61 dropped ``local_mode``.)
"""

from __future__ import annotations

import itertools
import logging
import multiprocessing as mp
import os
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hardware.errors import ConfigError, RegistryError

from ..data.store import EpisodeStore
from ..ray_tasks import cluster_cpus, ray_session
from .config import SynthConfig
from .pipeline import UnitResult, run_unit

logger = logging.getLogger(__name__)

BACKENDS = ("serial", "local", "ray")


@dataclass
class Progress:
    episodes: int
    """Episodes in the store now."""
    target: int
    units: int
    accepted_units: int
    replayed: int
    replay_ok: int
    elapsed_s: float
    start_episodes: int = 0
    """Episodes the store held when this run started."""

    @property
    def rate_per_s(self) -> float:
        """Episodes stored per second by this run."""
        return (self.episodes - self.start_episodes) / self.elapsed_s if self.elapsed_s > 0 else 0.0


def dataset_config(config: SynthConfig, seed: int) -> dict[str, Any]:
    """What the store records (and hashes): the synthesis config and the seed."""
    return {"producer": "dexmove synth", "seed": int(seed), "synthesis": config.to_dict()}


def stored_settings(out: str | Path) -> tuple[SynthConfig, int] | None:
    """The (config, seed) a dataset at ``out`` was made with, or None when there is no dataset there.
    Resuming with these continues the dataset whatever today's defaults are."""
    if not (Path(out) / "zarr.json").exists():
        return None
    attrs = EpisodeStore.open(out).attrs
    cfg = attrs.get("config") or {}
    if "synthesis" not in cfg:
        raise ConfigError(f"{out}: this dataset was not made by `dexmove synth` (no synthesis config stored)")
    return SynthConfig.from_dict(cfg["synthesis"]), int(cfg.get("seed", 0))


def _unit_ids(done: set[int]) -> Iterator[int]:
    return (u for u in itertools.count() if u not in done)


def _run_serial(seed: int, config: SynthConfig, ids: Iterator[int], workers: int) -> Iterator[UnitResult]:
    for u in ids:
        yield run_unit(seed, u, config)


def _windowed(submit: Callable[[int], Any], result: Callable[[Any], UnitResult], ids: Iterator[int],
              window: int) -> Iterator[UnitResult]:
    pending = []
    for u in itertools.islice(ids, window):
        pending.append(submit(u))
    while pending:
        res = result(pending.pop(0))
        nxt = next(ids, None)
        if nxt is not None:
            pending.append(submit(nxt))
        yield res


def _init_worker() -> None:

    os.environ.setdefault("OMP_NUM_THREADS", "1")


def _run_local(seed: int, config: SynthConfig, ids: Iterator[int], workers: int) -> Iterator[UnitResult]:

    ctx = mp.get_context("forkserver")
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_init_worker)
    try:
        yield from _windowed(lambda u: pool.submit(run_unit, seed, u, config), lambda f: f.result(), ids,
                             2 * workers)
    finally:  # units not started yet are dropped; running ones finish (at most `workers`)
        pool.shutdown(wait=True, cancel_futures=True)


def _run_ray(seed: int, config: SynthConfig, ids: Iterator[int], workers: int,
             address: str | None = None) -> Iterator[UnitResult]:
    with ray_session(address, workers, "synthesis on Ray (--ray)") as ray:
        remote = ray.remote(num_cpus=1)(run_unit)
        cfg_ref = ray.put(config)  # sent once, not with every unit
        n = workers if address is None else max(workers, cluster_cpus(ray, workers))
        yield from _windowed(lambda u: remote.remote(seed, u, cfg_ref), ray.get, ids, 2 * n)


def iter_units(seed: int, config: SynthConfig, done: set[int], backend: str = "serial", workers: int = 1,
               ray_address: str | None = None) -> Iterator[UnitResult]:
    """Results of the units not in ``done``, in unit order, from the chosen backend."""
    if backend not in BACKENDS:
        raise RegistryError(f"unknown synthesis backend {backend!r}; known: {list(BACKENDS)}")
    if workers < 1:
        raise ConfigError(f"workers must be >= 1, got {workers}")
    ids = _unit_ids(done)
    if backend == "serial":
        return _run_serial(seed, config, ids, workers)
    if backend == "local":
        return _run_local(seed, config, ids, workers)
    return _run_ray(seed, config, ids, workers, ray_address)


def synthesize(out: str | Path, config: SynthConfig, episodes: int, seed: int = 0, backend: str = "serial",
               workers: int = 1, resume: bool = False, ray_address: str | None = None, on_progress: Callable[[Progress], None] | None = None,
               max_units: int | None = None) -> Progress:
    """Fill the store at ``out`` until it holds ``episodes`` episodes (accepted, plus rejected ones when
    ``config.keep_rejected``). ``max_units`` bounds the units run in this call (benchmarks, tests)."""
    if episodes < 1:
        raise ConfigError(f"--episodes must be >= 1, got {episodes}")
    stored = stored_settings(out) if resume else None
    if stored is not None:  # compare settings, not hashes: fields added later keep their old meaning
        if stored != (config, seed):
            raise ConfigError(f"{out}: the existing dataset was made with another configuration or seed "
                              f"(seed {stored[1]}, now {seed}); resume with the same settings or choose "
                              f"another --out")
        store = EpisodeStore.open(out, mode="a", flush_every=10**9)
    else:
        store = EpisodeStore.create(out, dataset_config(config, seed), flush_every=10**9, exist_ok=resume)
    t0 = time.perf_counter()
    prog = Progress(store.num_episodes, episodes, 0, 0, 0, 0, 0.0, store.num_episodes)
    logger.info("synthesis into %s: %d of %d episodes stored, backend %s with %d worker(s), seed %d", out,
                store.num_episodes, episodes, backend, workers, seed)
    try:
        if store.num_episodes >= episodes:
            return prog
        results = iter_units(seed, config, store.done_units(), backend, workers, ray_address)
        try:
            for res in results:
                need = episodes - store.num_episodes
                take = res.episodes[:need]
                stats = {**res.stats, "stored": len(take)}
                for k, ep in enumerate(take):
                    store.append(ep, stats if k == len(take) - 1 else None)
                if not take:
                    store.mark_unit(res.unit_id, False, stats)
                store.flush()
                prog.units += 1
                prog.accepted_units += bool(take)
                prog.replayed += int(res.stats.get("replayed", 0))
                prog.replay_ok += int(res.stats.get("replay_ok", 0))
                prog.episodes = store.num_episodes
                prog.elapsed_s = time.perf_counter() - t0
                logger.debug("unit %s: %d episode(s) stored, %d/%d in the store", res.unit_id, len(take),
                             prog.episodes, episodes)
                if on_progress:
                    on_progress(prog)
                if store.num_episodes >= episodes or (max_units is not None and prog.units >= max_units):
                    break
        finally:
            close = getattr(results, "close", None)
            if close:
                close()
    finally:
        store.close()
    logger.info("synthesis: %d episodes in %s after %d units (%.1f s)", prog.episodes, out, prog.units,
                prog.elapsed_s)
    return prog

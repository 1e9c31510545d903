"""Where the trials of an evaluation, a suite or a rollout run: here, local processes or Ray tasks.

:func:`run_jobs` maps a module-level function over jobs

* in this process (one worker, no Ray, or a single job);
* in a ``spawn`` process pool of ``workers`` processes, each replaced after :data:`WORKER_TRIALS` jobs;
* as Ray tasks (``ray``: ``"auto"`` joins the running cluster, ``"host:port"`` another one, ``"local"``
  starts a one-node cluster of ``workers`` CPUs here; :mod:`dexmove.ray_tasks`), at most two per CPU of
  the cluster in flight, each Ray worker replaced after :data:`WORKER_TRIALS` tasks too.

Every job carries all it depends on (a trial spec, its seed, the configuration), so the results are the
same on every path and for any number of workers; only wall-clock fields differ. Results come back in
job order (``ordered``: a store that commits in trial order) or as they finish.
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable, Iterator, Sequence
from typing import TypeVar

from dexmove.ray_tasks import cluster_cpus, ray_address, ray_map, ray_session
from hardware.errors import ConfigError

__all__ = ["WORKER_TRIALS", "run_jobs"]

J = TypeVar("J")
R = TypeVar("R")

WORKER_TRIALS = 100
"""Trials a worker process runs before it is replaced: a simulated trial leaves about 10 MB behind in
native memory (MuJoCo / torch allocations not returned to the OS), which over a 30-trial-per-cell suite
would reach gigabytes per worker."""


def run_jobs(fn: Callable[[J], R], jobs: Sequence[J], workers: int = 1, ray: str | None = None,
             ordered: bool = False) -> Iterator[R]:
    """``fn(job)`` for every job, here, in ``workers`` spawn processes or on Ray (``ray``, see the module
    docstring); in job order with ``ordered``, else as they finish. ``fn`` must be module-level."""
    if workers < 1:
        raise ConfigError(f"workers must be >= 1, got {workers}")
    if not jobs:
        return
    if ray is not None:
        address = ray_address(ray)
        with ray_session(address, workers, "trials on Ray (--ray)") as session:
            cpus = workers if address is None else cluster_cpus(session, workers)
            yield from ray_map(session, fn, jobs, window=2 * cpus, ordered=ordered, max_calls=WORKER_TRIALS)
        return
    if workers == 1 or len(jobs) <= 1:
        yield from map(fn, jobs)
        return
    ctx = mp.get_context("spawn")
    with ctx.Pool(min(workers, len(jobs)), maxtasksperchild=WORKER_TRIALS) as pool:
        yield from (pool.imap if ordered else pool.imap_unordered)(fn, jobs)

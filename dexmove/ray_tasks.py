"""Ray for work that runs as independent tasks (synthesis units, evaluation trials, rollouts).

:func:`ray_session` joins a cluster (``address`` ``"auto"`` or ``"host:port"``) or, with no address,
starts a one-node cluster of ``num_cpus`` CPUs here and shuts it down afterwards; when Ray is already
initialised in this process (a notebook, a test) that session is used as it is. :func:`ray_map` runs a
function on a stream of jobs as ``ray.remote`` tasks, a bounded window of them in flight, and yields
the results in job order or as they finish.

The function and its jobs travel by pickle (cloudpickle), so a module-level function of an installed
package is sent by reference: every node of a cluster needs the same DexMove installed. Ray itself is
optional (the ``scale`` extra); without it the callers' local paths still work.
"""

from __future__ import annotations

import contextlib
import itertools
from collections.abc import Callable, Iterable, Iterator
from types import ModuleType
from typing import Any, TypeVar

from hardware.errors import ConfigError, DexMoveError
from hardware.optional import require

J = TypeVar("J")
R = TypeVar("R")

_DONE = object()
LOCAL = "local"
"""The ``--ray`` value that starts a one-node cluster here (with ``--workers`` CPUs)."""


def ray_address(value: str | None) -> str | None:
    """``--ray``'s value as the address :func:`ray_session` takes: ``"local"`` -> None (start a cluster
    here); ``"auto"`` and ``"host:port"`` unchanged. ConfigError on an empty value."""
    if value is None:
        return None
    value = value.strip()
    if not value:
        raise ConfigError("--ray needs 'auto' (the running cluster), 'host:port', or 'local' (a one-node "
                          "cluster started here)")
    return None if value == LOCAL else value


@contextlib.contextmanager
def ray_session(address: str | None, num_cpus: int, purpose: str) -> Iterator[ModuleType]:
    """The ``ray`` module, initialised: joined to ``address`` or a local cluster of ``num_cpus`` CPUs;
    shut down at the end if this call started it. ``purpose`` names the work in the install hint."""
    ray = require("ray", purpose)
    started = False
    if not ray.is_initialized():
        kwargs: dict[str, Any] = {"ignore_reinit_error": True, "include_dashboard": False, "log_to_driver": False}
        if address:
            kwargs["address"] = address
        else:
            kwargs["num_cpus"] = num_cpus
        ray.init(**kwargs)
        started = True
    try:
        yield ray
    finally:
        if started:
            ray.shutdown()


def cluster_cpus(ray: ModuleType, default: int) -> int:
    """CPUs of the cluster Ray is connected to (``default`` when it reports none)."""
    return max(1, int(ray.cluster_resources().get("CPU", default)))


def ray_map(ray: ModuleType, fn: Callable[[J], R], jobs: Iterable[J], window: int, ordered: bool = True,
            max_calls: int = 0) -> Iterator[R]:
    """``fn(job)`` for every job as Ray tasks of one CPU, at most ``window`` in flight; results in job
    order (``ordered``) or as they finish. ``max_calls`` > 0 replaces a worker process after that many
    tasks (native memory that a simulation leaves behind). Stopping the iteration cancels the tasks
    still queued. A task that raised a :class:`~hardware.errors.DexMoveError` re-raises it here as it
    was (its message, not Ray's remote traceback, so the CLI prints one line); any other exception
    keeps Ray's wrapper and traceback."""
    remote = ray.remote(num_cpus=1, max_calls=max_calls)(fn)
    it = iter(jobs)
    pending = [remote.remote(job) for job in itertools.islice(it, max(1, window))]
    try:
        while pending:
            if ordered:
                ref = pending.pop(0)
            else:
                ready, _ = ray.wait(pending, num_returns=1)
                ref = ready[0]
                pending.remove(ref)
            try:
                result = ray.get(ref)
            except ray.exceptions.RayTaskError as e:
                cause = getattr(e, "cause", None)
                if isinstance(cause, DexMoveError):
                    raise cause from None
                raise
            nxt = next(it, _DONE)
            if nxt is not _DONE:
                pending.append(remote.remote(nxt))
            yield result
    finally:
        for ref in pending:
            ray.cancel(ref)

"""The four fingertips' pipelines in worker processes: :class:`ProcessTactileBank`.

A thread pool (:class:`~.bank.TactileBank`) cannot run the numpy and Python glue between the OpenCV calls of
two fingers at once (the GIL), so on a small machine threads do not add speed. Here each worker process
owns the pipelines of some fingers (finger ``i`` goes to worker ``i % workers``) and keeps their state
(reference, tracker guesses, drift) between frames; the frames reach it through one block of shared memory
per worker (no copy through a pipe), and only the small :class:`~.processor.ProcessedFrame` results come
back. Results are the same as processing the fingers one after another in this process (each pipeline
is the same object, pickled once into its worker at start).

Workers are started with the ``spawn`` method (no fork of a process that may hold threads and devices):
starting takes about a second, so a driver starts the bank once at connect. A worker's exception (a bad
frame, say) is raised in the caller; a worker that dies raises :class:`~hardware.errors.DeviceError`.
"""

from __future__ import annotations

import multiprocessing as mp
import weakref
from collections.abc import Sequence
from multiprocessing.connection import Connection
from multiprocessing.shared_memory import SharedMemory

import cv2
import numpy as np

from ..errors import DeviceError
from .frames import check_frame
from .processor import ProcessedFrame, TactileProcessor

__all__ = ["ProcessTactileBank"]

START_TIMEOUT_S = 60.0
"""How long a worker may take to import and report ready (s)."""
REPLY_TIMEOUT_S = 10.0
"""How long a worker may take to answer one request (s): far beyond a frame's few milliseconds."""


def _serve(conn: Connection, shm_name: str, shape: tuple[int, int, int], processors: list[TactileProcessor]) -> None:
    """A worker's loop: ("process", present) -> results of the frames in shared memory; ("reference", j,
    frames) -> markers found; ("close",) -> exit. Errors are sent back, not raised here."""
    cv2.setNumThreads(1)  # one core per worker: the workers share the machine
    shm = SharedMemory(name=shm_name)
    frames = np.ndarray(shape, np.uint8, buffer=shm.buf)
    conn.send(("ready", None))
    try:
        while True:
            msg = conn.recv()
            try:
                if msg[0] == "close":
                    return
                if msg[0] == "process":
                    out = [p.process(frames[j]) if present else None
                           for j, (p, present) in enumerate(zip(processors, msg[1], strict=True))]
                    conn.send(("ok", out))
                elif msg[0] == "reference":
                    conn.send(("ok", processors[msg[1]].set_reference(msg[2])))
                else:
                    conn.send(("error", ValueError(f"unknown request {msg[0]!r}")))
            except Exception as exc:  # noqa: BLE001 - the caller re-raises it
                conn.send(("error", exc))
    finally:
        del frames
        shm.close()


def _release(procs: list, conns: list, shms: list) -> None:
    """Stop the workers and free the shared memory (also run when the bank is garbage-collected)."""
    for c in conns:
        try:
            c.send(("close",))
        except (OSError, ValueError):
            pass
    for p in procs:
        p.join(timeout=2.0)
        if p.is_alive():
            p.terminate()
            p.join(timeout=2.0)
    for c in conns:
        c.close()
    for s in shms:
        s.close()
        s.unlink()
    procs.clear()
    conns.clear()
    shms.clear()


class ProcessTactileBank:
    """N fingertip pipelines in ``workers`` processes (see the module docstring); the interface of
    :class:`~.bank.TactileBank`."""

    def __init__(self, processors: Sequence[TactileProcessor], workers: int | None = None):
        procs = list(processors)
        if not procs:
            raise ValueError("ProcessTactileBank: no processors")
        n = workers if workers is not None else min(len(procs), mp.cpu_count() or 1)
        if not 1 <= n <= len(procs):
            raise ValueError(f"ProcessTactileBank: workers must be in 1..{len(procs)} (one finger at least each), "
                             f"got {n}")
        self.workers = n
        self.fingers = len(procs)
        c = procs[0].model.config
        self._size = (c.width_px, c.height_px)
        self._groups = [list(range(w, len(procs), n)) for w in range(n)]
        ctx = mp.get_context("spawn")
        self._procs: list = []
        self._conns: list[Connection] = []
        self._shms: list[SharedMemory] = []
        self._bufs: list[np.ndarray] = []
        self._finalizer = weakref.finalize(self, _release, self._procs, self._conns, self._shms)
        try:
            for group in self._groups:
                shape = (len(group), c.height_px, c.width_px)
                shm = SharedMemory(create=True, size=int(np.prod(shape)))
                self._shms.append(shm)
                self._bufs.append(np.ndarray(shape, np.uint8, buffer=shm.buf))
                here, there = ctx.Pipe()
                p = ctx.Process(target=_serve, args=(there, shm.name, shape, [procs[i] for i in group]),
                                name=f"tactile-{len(self._procs)}", daemon=True)
                p.start()
                there.close()
                self._procs.append(p)
                self._conns.append(here)
            for w in range(n):
                self._reply(w, START_TIMEOUT_S)
        except BaseException:
            self.close()
            raise

    def _reply(self, w: int, timeout_s: float = REPLY_TIMEOUT_S):
        conn = self._conns[w]
        if not conn.poll(timeout_s):
            what = f"did not answer within {timeout_s:.0f} s" if self._procs[w].is_alive() else "has died"
            raise DeviceError(f"tactile worker {w} (fingers {self._groups[w]}) {what}")
        try:
            kind, value = conn.recv()
        except EOFError:
            raise DeviceError(f"tactile worker {w} (fingers {self._groups[w]}) has died") from None
        if kind == "error":
            raise value
        return value

    def _where(self, i: int) -> tuple[int, int]:
        w = i % self.workers
        return w, self._groups[w].index(i)

    def set_reference(self, i: int, frames: np.ndarray | Sequence[np.ndarray]) -> np.ndarray:
        """Finger ``i``'s unloaded reference frame(s); the markers found (33,)."""
        self._require_open()
        w, j = self._where(i)
        self._conns[w].send(("reference", j, frames))
        return self._reply(w)

    def process(self, frames: Sequence[np.ndarray | None]) -> list[ProcessedFrame | None]:
        """One frame per finger (None: no new frame, None comes back); in finger order."""
        self._require_open()
        if len(frames) != self.fingers:
            raise ValueError(f"ProcessTactileBank.process: {len(frames)} frames for {self.fingers} fingers")
        width, height = self._size
        for i, f in enumerate(frames):
            if f is not None:
                w, j = self._where(i)
                self._bufs[w][j] = check_frame(f, width, height, f"tactile frame of finger {i}")
        for w, group in enumerate(self._groups):
            self._conns[w].send(("process", [frames[i] is not None for i in group]))
        out: list[ProcessedFrame | None] = [None] * self.fingers
        for w, group in enumerate(self._groups):
            for i, res in zip(group, self._reply(w), strict=True):
                out[i] = res
        return out

    def _require_open(self) -> None:
        if not self._procs:
            raise DeviceError("ProcessTactileBank: closed")

    def close(self) -> None:
        self._bufs.clear()
        self._finalizer()

    def __enter__(self) -> ProcessTactileBank:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

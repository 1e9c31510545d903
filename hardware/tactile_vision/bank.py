"""The four fingertips' pipelines side by side: :class:`TactileBank` processes one frame per finger at a
time on a small thread pool.

OpenCV (Lucas-Kanade, resizing, the integral image and the Gaussian) releases the GIL, but it is only
about a quarter of a frame's CPU time; the numpy and Python glue between the calls holds it for the
small arrays of 33 markers, so on the 2-core development machine two threads were no faster than one
(docs/tactile.md). Worker processes (:class:`~.process_bank.ProcessTactileBank`, ``make_bank(...,
parallel="processes")``) run the glue side by side too, but pay for moving each frame between
processes; on the development machine, idle, one finger after another was the fastest of the three (the
USB driver's default, ``threads: 1``). Measure on the target machine with ``dexmove bench tactile``
(``four_finger_processes_frames_per_s``, ``four_finger_threads_frames_per_s``,
``four_finger_serial_frames_per_s``) before choosing (``TactileUSBConfig.parallel``).
OpenCV's own threads are set to one per call while the bank runs its pool, so the two do not
oversubscribe the cores. Results come back in finger order and are the same as processing the fingers
one after another (each processor keeps its own state and is used by one thread at a time).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Literal, get_args

import cv2
import numpy as np

from ..errors import check_choice
from .process_bank import ProcessTactileBank
from .processor import ProcessedFrame, TactileProcessor

__all__ = ["DEFAULT_PARALLEL", "Parallel", "TactileBank", "make_bank"]


class TactileBank:
    """N fingertip processors, their frames processed in parallel (see the module docstring)."""

    def __init__(self, processors: Sequence[TactileProcessor], threads: int | None = None):
        self.processors = list(processors)
        if not self.processors:
            raise ValueError("TactileBank: no processors")
        n = threads if threads is not None else min(len(self.processors), os.cpu_count() or 1)
        if n < 1:
            raise ValueError(f"TactileBank: threads must be >= 1, got {n}")
        self.threads = n
        self._pool = ThreadPoolExecutor(max_workers=n, thread_name_prefix="tactile") if n > 1 else None
        if self._pool is not None:
            cv2.setNumThreads(1)

    def set_reference(self, i: int, frames: np.ndarray | Sequence[np.ndarray]) -> np.ndarray:
        """Finger ``i``'s unloaded reference frame(s); the markers found (33,)."""
        return self.processors[i].set_reference(frames)

    def process(self, frames: Sequence[np.ndarray | None]) -> list[ProcessedFrame | None]:
        """One frame per processor (None: that finger has no new frame, None comes back); in finger order."""
        if len(frames) != len(self.processors):
            raise ValueError(f"TactileBank.process: {len(frames)} frames for {len(self.processors)} fingers")
        jobs = [(p, f) for p, f in zip(self.processors, frames, strict=True)]
        if self._pool is None:
            return [None if f is None else p.process(f) for p, f in jobs]
        return list(self._pool.map(lambda pf: None if pf[1] is None else pf[0].process(pf[1]), jobs))

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None

    def __enter__(self) -> TactileBank:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


Parallel = Literal["threads", "processes"]
"""How a bank runs the fingers side by side: a thread pool, or worker processes."""

DEFAULT_PARALLEL: Parallel = "threads"
"""How the USB tactile driver runs the fingers side by side when its config asks for more than one worker
(``parallel``); by default it asks for one (``threads: 1``: one finger after another), the fastest way on
the 2-core development machine, idle (``dexmove bench tactile``; docs/tactile.md)."""


def make_bank(processors: Sequence[TactileProcessor], workers: int | None = None,
              parallel: Parallel = "threads") -> TactileBank | ProcessTactileBank:
    """The bank of ``processors``: ``workers`` threads (1: one finger after another in the caller) or
    worker processes (each owning some fingers' pipelines); None: one per core, at most one per finger."""
    check_choice(parallel, get_args(Parallel), "parallel")
    if parallel == "threads":
        return TactileBank(processors, workers)
    return ProcessTactileBank(processors, workers)

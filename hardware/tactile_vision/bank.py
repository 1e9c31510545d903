"""The four fingertips' pipelines side by side: :class:`TactileBank` processes one frame per finger at a
time on a small thread pool.

Most of a frame's work is OpenCV (Lucas-Kanade, box and Gaussian filters, resizing), which releases the
GIL, so the fingers' frames can overlap; the numpy and Python glue between the calls does not. On the
2-core development machine the glue wins: two threads processed 513 frames/s against 633 for one thread
(idle machine), so the USB driver defaults to one thread (``TactileUSBConfig.threads``). Measure on the
target machine with ``dexmove bench tactile`` (``four_finger_frames_per_s``) before raising it.
OpenCV's own threads are set to one per call while the bank runs its pool, so the two do not
oversubscribe the cores. Results come back in finger order and are the same as processing the fingers
one after another (each processor keeps its own state and is used by one thread at a time).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor

import cv2
import numpy as np

from .processor import ProcessedFrame, TactileProcessor

__all__ = ["TactileBank"]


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

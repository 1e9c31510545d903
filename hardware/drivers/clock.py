"""The wall clock real devices run on (``time.monotonic``)."""

from __future__ import annotations

import time

from ..interfaces import Clock


class WallClock(Clock):
    """Real time: :meth:`now` is ``time.monotonic()`` (s), the time base of every driver's ``stamp_s``."""

    def now(self) -> float:
        return time.monotonic()

    def sleep(self, duration_s: float) -> None:
        if duration_s < 0:
            raise ValueError(f"cannot sleep a negative duration ({duration_s} s)")
        time.sleep(duration_s)

"""Watching runs: videos with an overlay, GIFs and rerun recordings, rendered apart from what the skills sense.

:mod:`.observe` (the observers' hooks: events and the clock), :mod:`.overlay` (targets, phase, force bars),
:mod:`.video` (:class:`~.video.RunVideo`), :mod:`.rerun_log` (:class:`~.rerun_log.RerunLog`, needs the ``viz``
extra), :func:`make_watch` (what the commands call).
"""

from .build import make_watch
from .observe import ObservedClock, RunObserver, RunState, Watch

__all__ = ["ObservedClock", "RunObserver", "RunState", "Watch", "make_watch"]

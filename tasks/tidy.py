"""Desk tidying (paper Sec. 5.5 iii): relocate every object of a layout file to its place.

The layout's targets become goals; the executor (:mod:`tasks.executor`) orders them with the planner
(occupied targets freed first, a parking spot when moves form a cycle), re-plans from the tracked poses
after every move, verifies and retries. The rig must be built on the layout's scene.
"""

from __future__ import annotations

from collections.abc import Callable

from hardware.errors import ConfigError
from hardware.rig import Rig
from skills import CancelToken

from .executor import ExecutorConfig, TaskEvent, TaskExecutor, TaskReport
from .layout import Layout

__all__ = ["tidy"]


def tidy(rig: Rig, layout: Layout, config: ExecutorConfig | None = None,
         events: Callable[[TaskEvent], None] | None = None, cancel: CancelToken | None = None,
         executor: TaskExecutor | None = None) -> TaskReport:
    """Tidy the desk on ``rig`` to ``layout``; returns the report (``success``: every object placed)."""
    if rig.scene is None or set(rig.scene.object_names) != set(layout.scene.object_names):
        raise ConfigError(f"layout {layout.source}: its scene {layout.scene.name!r} has objects "
                          f"{layout.scene.object_names}, the rig's scene "
                          f"{rig.scene.object_names if rig.scene else None}; build the rig on the layout's scene")
    ex = executor or TaskExecutor(rig, config, events, cancel)
    return ex.run(layout.goals())

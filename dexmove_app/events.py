"""How a task's progress reads to people: one formatter of :class:`~tasks.executor.TaskEvent` for the CLI
(stderr) and the TUI (its log), so both say the same thing in the same words."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

if TYPE_CHECKING:  # the formatter reads events; it needs no task machinery to import
    from tasks.executor import TaskEvent

__all__ = ["EVENTS_LOGGER", "Line", "Style", "event_lines", "log_event"]

EVENTS_LOGGER = "dexmove_app.events"
"""The logger :func:`log_event` writes to: task progress for log files (the CLI prints the same lines on
stderr already, so its screen handler leaves these records out)."""
logger = logging.getLogger(EVENTS_LOGGER)

Style = Literal["", "dim", "cyan", "green", "red", "yellow"]
"""A line's colour (rich style names): plans dim, steps cyan, results green or red, warnings yellow."""


@dataclass(frozen=True)
class Line:
    text: str
    style: Style = ""


def event_lines(e: TaskEvent) -> list[Line]:
    """The lines to show for ``e`` (none for events that only update a display, e.g. telemetry)."""
    d = e.data
    if e.kind == "plan":
        head = [Line(f"skill: {d['skill']}", "dim")] if d.get("skill") else []
        return head + [Line(f"plan {i + 1}: {m['kind']} {m['object']} -> ({m['x']:+.3f}, {m['y']:+.3f}) m, "
                            f"{m['yaw_deg']:+.0f} deg", "dim") for i, m in enumerate(d["moves"])]
    if e.kind == "step_start":
        return [Line(f"step {(e.step or 0) + 1}: {d['move_kind']} {d['object']} (attempt {d['attempt']})", "cyan")]
    if e.kind == "skill" and e.skill_event is not None:
        se = e.skill_event
        if se.kind in ("warning", "info") and se.data.get("message"):
            return [Line(f"{se.skill}: {se.data['message']}", "yellow" if se.kind == "warning" else "")]
        return []
    if e.kind == "step_done":
        r = d["result"]
        if not r["success"] and "crowded_by" in r:  # the skill left it alone: nothing was touched
            return [Line(f"  no room {r['object']}: {r['message']}", "yellow")]
        mark = "ok" if r["success"] else r["status"]
        return [Line(f"  {mark} {r['object']}: {r['pos_err_m'] * 100:.1f} cm, {r['yaw_err_deg']:.1f} deg, "
                     f"{r['time_s']:.1f} s - {r['message']}", "green" if r["success"] else "red")]
    if e.kind == "replan":
        return [Line(f"drift: {', '.join(d['drifted'])} moved; re-planning", "yellow")]
    if e.kind == "info":
        return [Line(str(d.get("message", "")), "yellow")]
    return []


def log_event(e: TaskEvent) -> None:
    """Log the lines of ``e`` (info; red and yellow lines - failures, drift, warnings - as warnings): the plan,
    each step and its result, re-plans and the skill's messages end up in ``--log-file``."""
    for line in event_lines(e):
        logger.log(logging.WARNING if line.style in ("red", "yellow") else logging.INFO, "%s", line.text)

"""Reading back a rerun recording (``dexmove replay FILE.rrd``): what it holds, and opening the viewer.

:func:`summarize_recording` reads an ``.rrd`` with the SDK's own reader (``rerun.chunk.RrdReader``) and says
which entities it holds, how many rows each and the span of the ``sim`` timeline: the check that a
recording is complete, and what the command prints where no viewer can open. :func:`viewer_command` is
the command line that opens it in the rerun viewer (``rerun FILE``, shipped with ``rerun-sdk``).
"""

from __future__ import annotations

import os
import shutil
import sys
from dataclasses import dataclass, field
from pathlib import Path

import rerun as rr

from hardware.errors import ConfigError

from .rerun_log import TIMELINE

__all__ = ["RecordingSummary", "has_display", "summarize_recording", "viewer_command"]


@dataclass
class RecordingSummary:
    """What an ``.rrd`` file holds: its recordings (application id, recording id), rows per entity path
    (``/world/objects/book``, ...), and the first and last time on the ``sim`` timeline (s)."""

    path: str
    recordings: list[tuple[str, str]]
    rows: dict[str, int] = field(default_factory=dict)
    sim_start_s: float | None = None
    sim_end_s: float | None = None

    @property
    def entities(self) -> list[str]:
        return sorted(self.rows)


def summarize_recording(path: Path) -> RecordingSummary:
    """Read ``path`` back (ConfigError when it is missing or not a rerun recording)."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such recording")
    try:
        reader = rr.chunk.RrdReader(path)
        stores = [(s.application_id, s.recording_id) for s in reader.recordings()]
        chunks = reader.stream().to_chunks()
    except (OSError, ValueError, RuntimeError) as e:
        raise ConfigError(f"{path}: not a rerun recording ({e})") from None
    summary = RecordingSummary(str(path), stores)
    lo, hi = None, None
    for c in chunks:
        summary.rows[c.entity_path] = summary.rows.get(c.entity_path, 0) + c.num_rows
        if TIMELINE in c.timeline_names and c.num_rows:
            times = c.to_record_batch().column(TIMELINE).cast("int64").to_numpy(zero_copy_only=False) / 1e9
            lo = float(times.min()) if lo is None else min(lo, float(times.min()))
            hi = float(times.max()) if hi is None else max(hi, float(times.max()))
    summary.sim_start_s, summary.sim_end_s = lo, hi
    return summary


def has_display() -> bool:
    """Whether a window can open here (X11 or Wayland, or a desktop OS)."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")) or sys.platform in ("darwin", "win32")


def viewer_command(path: Path) -> list[str]:
    """The command that opens ``path`` in the rerun viewer: the ``rerun`` executable beside this Python's,
    else ``python -m rerun``."""
    exe = Path(sys.executable).with_name("rerun")
    if exe.exists():
        return [str(exe), str(path)]
    found = shutil.which("rerun")
    return [found, str(path)] if found else [sys.executable, "-m", "rerun", str(path)]

"""The DexMove terminal UI (``dexmove tui``): language commands with a live view of the execution.

:class:`DexMoveApp` is the Textual app; :class:`TuiSession` the rig, executor and calls it makes (usable
without a terminal); :func:`render_map` and :func:`render_tactile` draw the map and the tactile panel.
"""

from .app import META_COMMANDS, DexMoveApp, run_tui
from .map_view import MapConfig, render_map
from .session import SessionConfig, Snapshot, Telemetry, TuiSession
from .tactile_view import FingerTouch, render_tactile, summarize_tactile

__all__ = ["META_COMMANDS", "DexMoveApp", "FingerTouch", "MapConfig", "SessionConfig", "Snapshot", "Telemetry",
           "TuiSession", "render_map", "render_tactile", "run_tui", "summarize_tactile"]

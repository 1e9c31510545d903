"""The TUI's widgets: map, execution panel, tactile panel, status bar, command input, confirm screen.

Widgets only display what they are given and forward what the user does; the app (``app.py``) calls the
session, which calls the task layer.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

from rich.text import Text
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.geometry import Size
from textual.screen import ModalScreen
from textual.widget import Widget
from textual.widgets import Button, DataTable, Input, ProgressBar, Static

from hardware.geometry import Pose2D
from hardware.scene import Scene

from .completion import CommandHistory, NameCompleter, SceneSuggester
from .map_view import fit_size, render_map
from .tactile_view import FingerTouch, render_tactile

__all__ = ["CommandInput", "ConfirmScreen", "ExecutionPanel", "MapView", "PHASES", "StatusBar", "TactilePanel",
           "goals_text"]

PHASES = ("perceive", "contact", "push", "verify")
"""The skill phases the execution panel shows in order."""


class MapView(Widget):
    """Top-down map of the table (see :mod:`.map_view`); :meth:`show` updates what it draws."""

    def __init__(self, scene: Scene | None = None, **kwargs: Any):
        super().__init__(**kwargs)
        self.scene = scene
        self.poses: dict[str, Pose2D] = {}
        self.targets: dict[str, Pose2D] = {}
        self.active: str | None = None
        self.hand_xy: tuple[float, float] | None = None
        self.waypoint: tuple[str, Pose2D] | None = None
        self.lost: frozenset[str] = frozenset()
        self.border_title = "table (top view, robot at the bottom)"
        self._cache: tuple[Any, Text] | None = None

    def show(self, scene: Scene | None = None, poses: dict[str, Pose2D] | None = None,
             targets: dict[str, Pose2D] | None = None, active: str | None | bool = False,
             hand_xy: tuple[float, float] | None | bool = False,
             waypoint: tuple[str, Pose2D] | None | bool = False, lost: Iterable[str] | None = None) -> None:
        """Update any of the inputs (``False``: keep the current value) and redraw if anything changed."""
        before = self._key()
        if scene is not None:
            self.scene = scene
        if poses is not None:
            self.poses = dict(poses)
        if targets is not None:
            self.targets = dict(targets)
        if active is not False:
            self.active = active  # type: ignore[assignment]
        if hand_xy is not False:
            self.hand_xy = hand_xy  # type: ignore[assignment]
        if waypoint is not False:
            self.waypoint = waypoint  # type: ignore[assignment]
        if lost is not None:
            self.lost = frozenset(lost)
        if self._key() != before:
            self.refresh()

    def _key(self) -> Any:
        def q(p: Pose2D) -> tuple[float, float, float]:  # below a millimetre nothing changes on screen
            return round(p.x, 3), round(p.y, 3), round(p.yaw, 2)

        return (id(self.scene), self.content_size.width, self.content_size.height,
                tuple(sorted((n, q(p)) for n, p in self.poses.items())),
                tuple(sorted((n, q(p)) for n, p in self.targets.items())), self.active,
                None if self.hand_xy is None else (round(self.hand_xy[0], 3), round(self.hand_xy[1], 3)),
                None if self.waypoint is None else (self.waypoint[0], q(self.waypoint[1])), self.lost)

    def get_content_width(self, container: Size, viewport: Size) -> int:
        """As wide as the map drawn at the available height needs (the table keeps its proportions)."""
        if self.scene is None:
            return 30
        return fit_size(self.scene, container.width, max(container.height - 2, 4))[1]

    def render(self) -> Text:
        if self.scene is None:
            return Text("starting the rig ...", style="dim")
        w, h = self.content_size.width, self.content_size.height
        if w < 8 or h < 4:
            return Text("(too small)")
        key = self._key()
        if self._cache is None or self._cache[0] != key:  # the grid is only sampled again when something moved
            self._cache = (key, render_map(self.scene, self.poses, w, h, self.targets, self.active,
                                           self.hand_xy, waypoint=self.waypoint, lost=self.lost).to_text())
        return self._cache[1]


def goals_text(goals: list[Any], title: str = "") -> Text:
    """Goals as lines ``object -> x, y (m), yaw (deg)  (why)``."""
    t = Text()
    if title:
        t.append(f"{title}\n", "bold")
    for i, g in enumerate(goals):
        t.append(f"{i + 1}. ", "dim")
        t.append(g.object, "bold")
        t.append(f" -> ({g.x:+.3f}, {g.y:+.3f}) m, {math.degrees(g.yaw):+.0f} deg")
        if getattr(g, "explanation", ""):
            t.append(f"  {g.explanation}", "dim italic")
        if i < len(goals) - 1:
            t.append("\n")
    return t


class ExecutionPanel(Vertical):
    """Current task, step, skill phase, progress (task and move) and a table of per-step results."""

    def compose(self) -> ComposeResult:
        yield Static("no task yet: type a command below", id="task")
        yield Static("", id="step")
        yield Static(self._phase_text(""), id="phase")
        with Horizontal(id="bars"):
            yield Static("task ", classes="bar-label")
            yield ProgressBar(total=1, show_eta=False, id="task-progress")
            yield Static(" move ", classes="bar-label")
            yield ProgressBar(total=100, show_eta=False, id="move-progress")
        table: DataTable = DataTable(id="results", zebra_stripes=True, cursor_type="none")
        table.add_columns("#", "object", "move", "result", "pos err", "yaw err", "time")
        yield table

    def on_mount(self) -> None:
        self.border_title = "execution"

    @staticmethod
    def _phase_text(current: str) -> Text:
        t = Text("phase: ")
        for i, p in enumerate(PHASES):
            t.append(p, "bold reverse green" if p == current else "dim")
            if i < len(PHASES) - 1:
                t.append(" > ", "dim")
        if current and current not in PHASES:
            t.append(f"  ({current})", "yellow")
        return t

    def set_task(self, text: Text | str) -> None:
        self.query_one("#task", Static).update(text)

    def set_step(self, text: Text | str) -> None:
        self.query_one("#step", Static).update(text)

    def set_phase(self, phase: str) -> None:
        self.query_one("#phase", Static).update(self._phase_text(phase))

    def set_task_progress(self, done: int, total: int) -> None:
        self.query_one("#task-progress", ProgressBar).update(total=max(total, 1), progress=done)

    def set_move_progress(self, fraction: float) -> None:
        self.query_one("#move-progress", ProgressBar).update(progress=100.0 * min(max(fraction, 0.0), 1.0))

    def clear_results(self) -> None:
        self.query_one("#results", DataTable).clear()

    def add_result(self, step: int, r: dict[str, Any]) -> None:
        if r["success"]:
            mark = Text("ok", "bold green")
        elif "crowded_by" in r:  # left alone for want of room for the hand: nothing was touched
            mark = Text("no room", "bold yellow")
        else:
            mark = Text(r["status"], "bold red")
        self.query_one("#results", DataTable).add_row(
            str(step + 1), r["object"], r["kind"], mark, f"{r['pos_err_m'] * 100:.1f} cm",
            f"{r['yaw_err_deg']:.1f} deg", f"{r['time_s']:.1f} s")


class TactilePanel(Static):
    """Per finger: normal load bar, shear arrow and bar (see :mod:`.tactile_view`)."""

    def on_mount(self) -> None:
        self.border_title = "tactile (normal | shear)"

    def show(self, touches: list[FingerTouch]) -> None:
        if not touches:
            self.update(Text("no tactile data", style="dim"))
            return
        self.update(render_tactile(touches, max(self.content_size.width, 40)))


class StatusBar(Static):
    """One line: SIM or HARDWARE, scene, skill, perception (``model`` flagged: privileged), state, clock."""

    def show(self, mode: str, scene: str, skill: str, state: str, time_s: float | None = None,
             perception: str = "camera") -> None:
        t = Text()
        if mode == "hardware":
            t.append(" HARDWARE ", "bold white on red")
        else:
            t.append(" SIM ", "bold black on green")
        t.append(f"  scene {scene}  |  skill {skill}  |  ")
        if perception != "camera":
            t.append(f"{perception} clouds (privileged)", "bold magenta")
            t.append("  |  ")
        style = {"running": "bold yellow", "stopped": "bold red", "idle": "green"}.get(state.split()[0], "")
        t.append(state, style)
        if time_s is not None:
            t.append(f"  |  t = {time_s:.1f} s")
        self.update(t)


class CommandInput(Input):
    """The command line: up/down walk the history, Tab accepts the greyed completion."""

    BINDINGS = [
        Binding("up", "history_older", "Older command", show=False),
        Binding("down", "history_newer", "Newer command", show=False),
        Binding("tab", "accept_completion", "Complete", show=False),
    ]

    def __init__(self, completer: NameCompleter, **kwargs: Any):
        super().__init__(suggester=SceneSuggester(completer), **kwargs)
        self.history = CommandHistory()

    @property
    def completer(self) -> NameCompleter:
        assert isinstance(self.suggester, SceneSuggester)
        return self.suggester.completer

    def set_completer(self, completer: NameCompleter) -> None:
        assert isinstance(self.suggester, SceneSuggester)
        self.suggester.completer = completer

    def action_history_older(self) -> None:
        self.value = self.history.older(self.value)
        self.cursor_position = len(self.value)

    def action_history_newer(self) -> None:
        self.value = self.history.newer()
        self.cursor_position = len(self.value)

    def action_accept_completion(self) -> None:
        done = self.completer.complete(self.value)
        if done is not None:
            self.value = done
            self.cursor_position = len(self.value)


class ConfirmScreen(ModalScreen[bool]):
    """The parsed goals and a yes/no question before anything moves; dismisses with True to run."""

    BINDINGS = [
        Binding("y,enter", "answer(True)", "Run"),
        Binding("n,escape", "answer(False)", "Cancel"),
    ]

    def __init__(self, title: str, body: Text, hardware: bool):
        super().__init__()
        self.title_text = title
        self.body = body
        self.hardware = hardware

    def compose(self) -> ComposeResult:
        with Vertical(id="confirm-box"):
            yield Static(Text(self.title_text, "bold"), id="confirm-title")
            if self.hardware:
                yield Static(Text("HARDWARE: the real robot will move. Keep the stop key (Esc) at hand.",
                                  "bold white on red"))
            yield Static(self.body, id="confirm-goals")
            with Horizontal(id="confirm-buttons"):
                yield Button("Run (y)", variant="success", id="yes")
                yield Button("Cancel (n)", variant="error", id="no")

    def on_button_pressed(self, event: Button.Pressed) -> None:
        self.dismiss(event.button.id == "yes")

    def action_answer(self, yes: bool) -> None:
        self.dismiss(yes)

"""``dexmove tui``: the Textual app for language commands with a live view of the execution.

Screen: the table map (left), the execution and tactile panels (right), the log, the command line and
the status bar (SIM or HARDWARE). Everything that touches the rig runs in Textual thread workers:
building the rig, parsing (the embedding model may load), executing; they post messages back
(:mod:`.messages`), so the UI never blocks and the stop key (Esc) acts at once: it cancels the running
task's token and calls ``rig.stop`` (and the safety monitor's emergency stop on hardware) from the UI
thread (:meth:`TuiSession.stop`).

A command is parsed first and its goals are shown (panel and target outlines on the map); on hardware,
and in simulation unless ``confirm_in_sim`` is off, a confirm screen asks before anything moves.
Meta commands start with a colon: ``:layout PATH``, ``:tidy [PATH]``, ``:clear``, ``:help``, ``:quit``.
"""

from __future__ import annotations

import math
from typing import Any, TypeVar

from rich.text import Text
from textual import work
from textual.app import App, ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.widget import Widget
from textual.widgets import Footer, RichLog

from hardware.errors import DexMoveError
from hardware.geometry import Pose2D
from tasks.executor import TaskEvent

from ..events import event_lines
from .completion import NameCompleter, scene_names
from .messages import (
    CommandFailed,
    GoalsParsed,
    SessionFailed,
    SessionReady,
    TaskEventMessage,
    TaskFinished,
    TelemetryMessage,
)
from .session import SessionConfig, Telemetry, TuiSession
from .widgets import CommandInput, ConfirmScreen, ExecutionPanel, MapView, StatusBar, TactilePanel, goals_text

__all__ = ["META_COMMANDS", "DexMoveApp", "run_tui"]

W = TypeVar("W", bound=Widget)

META_COMMANDS = {
    ":layout": ":layout PATH - load a layout file (YAML) and show its targets",
    ":tidy": ":tidy [PATH] - tidy the desk to the loaded (or given) layout",
    ":clear": ":clear - release the stop latch (needed on hardware after a stop)",
    ":help": ":help - this list",
    ":quit": ":quit - leave (the robot is stopped and the rig closed)",
}


class DexMoveApp(App[None]):
    """The DexMove terminal UI. Pass ``session`` to use an existing one (tests), else it is built from ``config``."""

    CSS_PATH = "dexmove.tcss"
    TITLE = "DexMove"
    BINDINGS = [
        Binding("escape", "stop", "Stop motion"),
        Binding("ctrl+t", "tidy", "Tidy to layout"),
        Binding("ctrl+l", "clear_log", "Clear log"),
        Binding("ctrl+q", "quit", "Quit"),
    ]

    def __init__(self, config: SessionConfig | None = None, session: TuiSession | None = None,
                 map_hz: float = 4.0):
        super().__init__()
        self.config = session.config if session is not None else (config or SessionConfig())
        self.session: TuiSession | None = session
        self.map_hz = map_hz
        self.state = "starting"
        self.goals: Any = None
        self.report: Any = None
        self._parsing = False
        self._plan_total = 0
        self._steps_done = 0
        self._move: tuple[str, Pose2D, Pose2D] | None = None  # object, start, target of the running step
        self._last_poses: dict[str, Pose2D] = {}
        self._owns_session = False  # a session this app built is closed when it exits
        self.touches: list[Any] = []
        """The newest tactile summary shown (FingerTouch per finger)."""
        self._read_error = ""
        self._widgets: dict[str, Widget] = {}

    # ------------------------------------------------------------------ layout
    def compose(self) -> ComposeResult:
        with Horizontal(id="main"):
            yield MapView(id="map")
            with Vertical(id="side"):
                yield ExecutionPanel(id="execution")
                yield TactilePanel(id="tactile")
        yield RichLog(id="log", markup=False, wrap=True, max_lines=500)
        yield CommandInput(NameCompleter([], META_COMMANDS), id="command",
                           placeholder="a command, e.g. 'move the book to region 1'  (:help for more)")
        yield StatusBar(id="status")
        yield Footer()

    def on_mount(self) -> None:
        for selector in ("#map", "#execution", "#tactile", "#log", "#command", "#status"):
            self._widgets[selector] = self.query_one(selector)
        self._q("#log", RichLog).border_title = "log"
        self._q("#command", CommandInput).focus()  # typing goes to the command line from the start
        self._status()
        if self.session is not None:
            self.post_message(SessionReady(self.session))
        else:
            self._build_session()
        self.set_interval(1.0 / self.map_hz, self._tick)

    def on_unmount(self) -> None:
        if self.session is not None and self._owns_session:
            self.session.close()

    # ------------------------------------------------------------------ helpers
    def _q(self, selector: str, expect_type: type[W]) -> W:
        """A widget of the main screen, found once at mount (``App.query_one`` would search the confirm
        dialog while it is open, and nothing while the app shuts down and late messages still arrive)."""
        widget = self._widgets.get(selector)
        if widget is None:
            widget = self._widgets[selector] = self.screen_stack[0].query_one(selector, expect_type)
        assert isinstance(widget, expect_type)
        return widget

    def log_line(self, text: str | Text, style: str = "") -> None:
        self._q("#log", RichLog).write(Text(text, style) if isinstance(text, str) else text)

    @property
    def busy(self) -> bool:
        return self._parsing or (self.session is not None and self.session.running)

    def _status(self, time_s: float | None = None) -> None:
        s = self.session
        bar = self._q("#status", StatusBar)
        if s is None:
            bar.show("hardware" if self.config.hardware else "sim", self.config.scene or "default", "-", self.state)
            return
        bar.show(s.mode, s.scene.name, s.skill_name, self.state, time_s, s.rig.perception)

    def _tick(self) -> None:
        """Idle refresh of the map and tactile panel (a task's own telemetry does it while one runs)."""
        if self.session is not None and not self.busy:
            self._read_idle()

    @work(thread=True, exclusive=True, group="tick")
    def _read_idle(self) -> None:
        assert self.session is not None
        try:
            snap = self.session.idle_snapshot()
        except DexMoveError as exc:
            message = f"sensor read failed: {exc}"
            if message != self._read_error:  # a lasting fault is logged once, not four times a second
                self._read_error = message
                self.call_from_thread(self.log_line, message, "red")
            return
        self._read_error = ""
        if snap is not None:
            self.post_message(TelemetryMessage(Telemetry(snap)))

    def _show_snapshot(self, snap: Any) -> None:
        self._last_poses = dict(snap.poses)
        self.touches = snap.touches
        self._q("#map", MapView).show(poses=snap.poses, hand_xy=snap.hand_xy, lost=snap.lost)
        self._q("#tactile", TactilePanel).show(snap.touches)
        self._status(snap.time_s)

    # ------------------------------------------------------------------ session
    @work(thread=True, exclusive=True, group="rig")
    def _build_session(self) -> None:
        try:
            session = TuiSession(self.config)
        except (DexMoveError, OSError) as exc:
            self.post_message(SessionFailed(exc))
            return
        self._owns_session = True
        self.post_message(SessionReady(session))

    def on_session_ready(self, message: SessionReady) -> None:
        self.session = s = message.session
        self.state = "idle"
        self._q("#map", MapView).show(scene=s.scene)
        self._q("#command", CommandInput).set_completer(NameCompleter(scene_names(s.scene), META_COMMANDS))
        mode = "HARDWARE (the real robot)" if s.mode == "hardware" else "simulation"
        self.log_line(f"{mode} ready: scene {s.scene.name!r}, objects {', '.join(s.scene.object_names)}", "green")
        self.log_line("type a command and Enter; Tab completes names; Up/Down history; Esc stops; :help", "dim")
        if s.layout is not None:
            self._show_layout(s.layout)
        self._show_snapshot(s.snapshot())  # nothing runs yet: read the devices once, here
        self._status()

    def on_session_failed(self, message: SessionFailed) -> None:
        self.state = "error"
        self.log_line(f"could not start the rig: {message.error}", "bold red")
        self._q("#execution", ExecutionPanel).set_task(Text(f"rig failed: {message.error}", "red"))
        self._status()

    # ------------------------------------------------------------------ commands
    def on_input_submitted(self, event: CommandInput.Submitted) -> None:
        text = event.value.strip()
        box = self._q("#command", CommandInput)
        box.history.add(text)
        box.value = ""
        if not text:
            return
        self.log_line(f"> {text}", "bold")
        if text.startswith(":"):
            self._meta(text)
            return
        if self.session is None:
            self.log_line("the rig is not ready yet", "yellow")
            return
        if self.busy:
            self.log_line("busy: a task is running (Esc stops it)", "yellow")
            return
        self._clear_outcome()
        self._parsing = True
        self.state = "parsing"
        self._status()
        self._parse(text)

    def _clear_outcome(self) -> None:
        """Forget the previous command's outcome on screen: a new command starts from a clean panel."""
        self.report = None
        panel = self._q("#execution", ExecutionPanel)
        panel.clear_results()
        panel.set_step("")
        panel.set_phase("")

    def _meta(self, text: str) -> None:
        word, _, arg = text.partition(" ")
        arg = arg.strip()
        if word == ":help":
            for line in META_COMMANDS.values():
                self.log_line(line)
            return
        if word == ":quit":
            self.exit()
            return
        if self.session is None:
            self.log_line("the rig is not ready yet", "yellow")
            return
        if word == ":clear":
            self.session.clear_stop()
            self.state = "idle"
            self.log_line("stop latch released", "green")
            self._status()
        elif word == ":layout":
            if not arg:
                self.log_line("usage: :layout PATH (e.g. tasks/data/desk_tidy.yaml)", "yellow")
                return
            try:
                self._show_layout(self.session.load_layout(arg))
            except DexMoveError as exc:
                self._show_error(text, exc)
        elif word == ":tidy":
            try:
                if arg:
                    self._show_layout(self.session.load_layout(arg))
            except DexMoveError as exc:
                self._show_error(text, exc)
                return
            self.action_tidy()
        else:
            self.log_line(f"unknown command {word!r}; known: {', '.join(META_COMMANDS)}", "yellow")

    def _show_layout(self, layout: Any) -> None:
        goals = layout.goals()
        self.goals = None
        self._q("#execution", ExecutionPanel).set_task(goals_text(goals, f"layout {layout.source}"))
        self._q("#map", MapView).show(targets={g.object: g.pose for g in goals}, active=None)
        self.log_line(f"layout {layout.source}: {len(goals)} targets; ':tidy' or Ctrl+T runs it", "cyan")

    @work(thread=True, group="parse")
    def _parse(self, text: str) -> None:
        assert self.session is not None
        try:
            goals = self.session.parse(text)
        except DexMoveError as exc:
            self.post_message(CommandFailed(text, exc))
            return
        self.post_message(GoalsParsed(text, goals))

    def on_goals_parsed(self, message: GoalsParsed) -> None:
        self._parsing = False
        assert self.session is not None
        goals = message.goals
        self.goals = goals
        body = goals_text(goals.goals, f"goals for: {message.text}")
        self._q("#execution", ExecutionPanel).set_task(body)
        self._q("#map", MapView).show(targets={g.object: g.pose for g in goals.goals}, active=None)
        for g in goals.goals:
            self.log_line(f"goal: {g.object} -> ({g.x:+.3f}, {g.y:+.3f}) m, {g.yaw_deg:+.0f} deg - {g.explanation}",
                          "cyan")
        if self.session.confirm_required:
            self.state = "confirm"
            self._status()
            self.push_screen(ConfirmScreen(f"Run {len(goals.goals)} goal(s)?", body, self.session.mode == "hardware"),
                             lambda yes: self._confirmed(yes, goals))
        else:
            self._start(goals, None)

    def _confirmed(self, yes: bool | None, goals: Any) -> None:
        if yes:
            self._start(goals, None)
        else:
            self.state = "idle"
            self.log_line("not run (cancelled at the confirm step)", "yellow")
            self._status()

    def on_command_failed(self, message: CommandFailed) -> None:
        self._parsing = False
        self._show_error(message.text, message.error)

    def _show_error(self, text: str, exc: BaseException) -> None:
        from tasks import (
            ClarificationError,  # lazy: tasks takes about 0.9 s to import; only this path needs it
        )

        if isinstance(exc, ClarificationError):  # a question to the person; nothing moved
            t = Text.assemble(("question: ", "bold yellow"), str(exc))
            if exc.candidates:
                t.append(f"\ndid you mean {' or '.join(repr(c) for c in exc.candidates[:4])}? Type the command "
                         "again naming it.", "yellow")
            self.log_line(t)
        else:
            t = Text.assemble((f"{type(exc).__name__}: ", "bold red"), str(exc))
            self.log_line(t)
        self._q("#execution", ExecutionPanel).set_task(Text.assemble(f"{text}\n", t))
        self.state = "stopped" if self.session is not None and self.session.stopped_reason else "idle"
        self._status()

    # ------------------------------------------------------------------ execution
    def action_tidy(self) -> None:
        if self.session is None or self.busy:
            self.log_line("busy or not ready", "yellow")
            return
        layout = self.session.layout
        if layout is None:
            self.log_line("no layout loaded: ':layout PATH' first (e.g. tasks/data/desk_tidy.yaml)", "yellow")
            return
        if self.session.confirm_required:
            self.state = "confirm"
            self._status()
            self.push_screen(ConfirmScreen(f"Tidy to {layout.source}?", goals_text(layout.goals()),
                                           self.session.mode == "hardware"),
                             lambda yes: self._start(None, layout) if yes else self._confirmed(False, None))
        else:
            self._start(None, layout)

    def _start(self, goals: Any, layout: Any) -> None:
        assert self.session is not None
        panel = self._q("#execution", ExecutionPanel)
        panel.clear_results()
        panel.set_task_progress(0, 1)
        panel.set_move_progress(0.0)
        self._steps_done, self._plan_total, self._move = 0, 0, None
        self.state = "running"
        self._status()
        self._execute(goals, layout)

    @work(thread=True, exclusive=True, group="task")
    def _execute(self, goals: Any, layout: Any) -> None:
        assert self.session is not None

        def listen(item: Any) -> None:
            self.post_message(TelemetryMessage(item) if isinstance(item, Telemetry) else TaskEventMessage(item))

        try:
            report = self.session.tidy(layout, listen) if layout is not None else self.session.run_goals(goals, listen)
        except DexMoveError as exc:
            self.post_message(CommandFailed("task", exc))
            return
        self.post_message(TaskFinished(report))

    def on_task_event_message(self, message: TaskEventMessage) -> None:
        """Update the panels for a task event, then log what the CLI prints for it (:mod:`dexmove_app.events`)."""
        e = message.event
        update = {"plan": self._on_plan, "step_start": self._on_step_start, "skill": self._on_skill_event,
                  "step_done": self._on_step_done}.get(e.kind)
        if update is not None:
            update(e)
        for line in event_lines(e):
            self.log_line(line.text, line.style)

    def _on_plan(self, e: TaskEvent) -> None:
        self._plan_total = len(e.data["moves"])
        self._q("#execution", ExecutionPanel).set_task_progress(0, self._plan_total)

    def _on_step_start(self, e: TaskEvent) -> None:
        d, panel = e.data, self._q("#execution", ExecutionPanel)
        target = d["goal"].pose
        start = self._last_poses.get(d["object"], target)
        self._move = (d["object"], start, target)
        self._plan_total = max(self._plan_total, self._steps_done + 1)
        panel.set_task_progress(self._steps_done, self._plan_total)
        panel.set_move_progress(0.0)
        panel.set_step(Text.assemble((f"step {(e.step or 0) + 1}/{self._plan_total}: ", "bold"),
                                     f"{d['move_kind']} {d['object']} (attempt {d['attempt']})  ",
                                     (d.get("reason", ""), "dim")))
        mv = self._q("#map", MapView)
        if d["move_kind"] == "place":  # a goal (or a parked object's way home): outline it as a target
            mv.show(targets={**mv.targets, d["object"]: target}, active=d["object"], waypoint=None)
        else:  # via point or parking spot: dotted, the goal's outline stays
            mv.show(active=d["object"], waypoint=(d["object"], target))

    def _on_skill_event(self, e: TaskEvent) -> None:
        se = e.skill_event
        if se is None:
            return
        if se.kind == "phase":
            self._q("#execution", ExecutionPanel).set_phase(str(se.data.get("phase", "")))
        elif se.data.get("waypoint") and self._move is not None:  # the skill's own via point (a swing)
            wx, wy, wyaw = (float(v) for v in se.data["waypoint"])
            self._q("#map", MapView).show(active=self._move[0], waypoint=(self._move[0], Pose2D(wx, wy, wyaw)))

    def _on_step_done(self, e: TaskEvent) -> None:
        r, panel = e.data["result"], self._q("#execution", ExecutionPanel)
        self._steps_done += 1
        panel.add_result(e.step if e.step is not None else self._steps_done - 1, r)
        panel.set_task_progress(self._steps_done, max(self._plan_total, self._steps_done))
        if r["success"]:
            panel.set_move_progress(1.0)

    def on_telemetry_message(self, message: TelemetryMessage) -> None:
        snap = message.telemetry.snapshot
        self._show_snapshot(snap)
        if self._move is not None and message.telemetry.phase:
            name, start, target = self._move
            pose = snap.poses.get(name)
            if pose is not None:
                self._q("#execution", ExecutionPanel).set_move_progress(_move_fraction(start, pose, target))

    def on_task_finished(self, message: TaskFinished) -> None:
        report = self.report = message.report
        assert self.session is not None
        panel = self._q("#execution", ExecutionPanel)
        panel.set_phase("")
        style = {"succeeded": "bold green", "cancelled": "bold yellow"}.get(report.status, "bold red")
        summary = Text.assemble((f"{report.status}", style), f": {report.message}")
        for name, o in report.objects.items():  # every object that moved or should have: start -> final
            if o.status == "untouched" and o.goal is None:
                continue
            good = o.status in ("placed", "restored")
            summary.append(f"\n  {name}: {o.status}  ({o.start.x:+.3f}, {o.start.y:+.3f}) -> ({o.final.x:+.3f}, "
                           f"{o.final.y:+.3f}) m" + (f"  {o.note}" if o.note else ""), "green" if good else "red")
        if report.status == "cancelled":
            clear = "type ':clear' when it is safe" if self.session.mode == "hardware" else "the next command clears it"
            summary.append(f"\nrobot stopped and holding; {clear}", "yellow")
        panel.set_step(summary)
        self.log_line(summary)
        self.state = "stopped" if self.session.stopped_reason else "idle"
        self._move = None
        self._q("#map", MapView).show(active=None, waypoint=None)
        self._status()

    def action_stop(self) -> None:
        """The stop key: cancel the task and halt arm and hand now (also when nothing runs)."""
        if self.session is None:
            return
        running = self.session.stop("stop key (Esc)")
        self.state = "stopped"
        self.log_line("STOP: " + ("task cancelled, arm and hand halted" if running else "arm and hand halted"),
                      "bold red")
        self._status()

    def action_clear_log(self) -> None:
        self._q("#log", RichLog).clear()


def _move_fraction(start: Pose2D, pose: Pose2D, target: Pose2D) -> float:
    """How far a move has come, in [0, 1]: by position, or by yaw for a rotation in place."""
    d0 = start.distance_to(target)
    if d0 > 0.005:
        return 1.0 - min(pose.distance_to(target) / d0, 1.0)
    y0 = abs(start.yaw_error_to(target))
    return 1.0 - min(abs(pose.yaw_error_to(target)) / y0, 1.0) if y0 > math.radians(3) else 1.0


def run_tui(config: SessionConfig) -> None:
    """Build the session (bad input raises here, before the screen opens), run the app until the user
    quits, then stop the robot and close the rig."""
    session = TuiSession(config)
    try:
        DexMoveApp(session=session).run()
    finally:
        session.close()


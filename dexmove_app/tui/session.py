"""The TUI's session: one rig, one task executor, and the calls the screens make (no Textual in here).

A :class:`TuiSession` builds and connects the rig (simulated by default, the real robot with a hardware
config), keeps one :class:`tasks.TaskExecutor` for the whole session (so "it" and "put it back" refer
to earlier commands) and offers what the UI needs:

* :meth:`parse` - text -> :class:`tasks.GoalSet` against the tracked scene (ClarificationError before
  anything moves);
* :meth:`run_goals` / :meth:`tidy` - execute, reporting :class:`tasks.TaskEvent`\\ s to a listener; they
  block, so the app calls them from a worker thread;
* :meth:`stop` - callable from any thread: cancels the running task's :class:`~skills.CancelToken` and
  calls ``rig.stop`` (and the safety monitor's emergency stop on hardware) at once;
* :meth:`snapshot` - tracked poses, the hand position and the tactile summary, for the map and panels.

While a task runs, the listener receives :class:`Telemetry` (a snapshot taken in the worker thread, at
most ``telemetry_hz`` times a wall-clock second) so the UI thread never touches the devices mid-step.
In simulation ``sim_speed`` paces the run to that many simulated seconds per wall second (1: real
time, so a person can follow it; 0: as fast as the computer goes).
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hardware.errors import ConfigError, SafetyError
from hardware.geometry import Pose2D
from hardware.interfaces.arm import ArmKind
from hardware.rig import Perception, Rig
from hardware.scene import Scene
from skills import CancelToken
from tasks import (
    ExecutorConfig,
    GoalSet,
    Layout,
    TaskEvent,
    TaskExecutor,
    TaskReport,
    load_layout,
    parse_command,
)
from tasks.parsing import get_parser

from .tactile_view import FingerTouch, summarize_tactile

__all__ = ["SessionConfig", "Snapshot", "Telemetry", "TuiSession"]


@dataclass(frozen=True)
class SessionConfig:
    """How ``dexmove tui`` builds its rig and runs tasks."""

    scene: str | None = None
    """Builtin scene name or scene YAML path (sim); None: the default scene."""
    hardware: Path | None = None
    """Hardware configuration file: the real robot (``scene`` then describes the real table). None: simulation."""
    seed: int = 0
    skill: str | None = None
    """Skill that moves objects (None: the task layer's DEFAULT_SKILL, move_object_to_pose (DexMove); single_contact_push for the pusher)."""
    max_attempts: int = 3
    parser: str = "offline"
    parser_options: dict[str, Any] = field(default_factory=dict)
    confirm_in_sim: bool = True
    """Ask before executing parsed goals in simulation (always asked on hardware)."""
    sim_speed: float = 1.0
    """Simulated seconds per wall second in simulation; 0: unpaced."""
    telemetry_hz: float = 10.0
    """Live snapshots per wall second while a task runs."""
    layout: Path | None = None
    """A layout file loaded at start (``:tidy`` runs it)."""
    arm: ArmKind = "floating"
    """Simulation: what carries the hand (``fr3``: the Franka arm through IK)."""
    perception: Perception = "camera"
    """Simulation: where the skill's object clouds come from (:data:`hardware.rig.Perception`)."""

    def __post_init__(self) -> None:
        if self.sim_speed < 0 or not math.isfinite(self.sim_speed):
            raise ConfigError(f"--speed must be >= 0 (0: unpaced), got {self.sim_speed}")
        if self.telemetry_hz <= 0:
            raise ConfigError(f"SessionConfig.telemetry_hz must be > 0, got {self.telemetry_hz}")
        if self.max_attempts < 1:
            raise ConfigError(f"--max-attempts must be >= 1, got {self.max_attempts}")


@dataclass(frozen=True)
class Snapshot:
    """What the map and the tactile panel show: poses (m, rad), wrist (x, y) (m), touches, clock time (s)."""

    poses: dict[str, Pose2D]
    hand_xy: tuple[float, float] | None
    touches: list[FingerTouch]
    time_s: float
    lost: tuple[str, ...] = ()


@dataclass(frozen=True)
class Telemetry:
    """A live snapshot taken during a run (given to the listener alongside TaskEvents)."""

    snapshot: Snapshot
    phase: str = ""


Listener = Callable[[TaskEvent | Telemetry], None]


class TuiSession:
    """See the module docstring. ``rig`` (already built, not connected) replaces building one from ``config``."""

    def __init__(self, config: SessionConfig | None = None, rig: Rig | None = None):
        from hardware.sim import (  # lazy: the simulator loads only when something is simulated
            SimRigSettings,
            build_sim_rig,
        )

        from ..rig import (  # lazy: dexmove_app.rig takes about 0.6 s to import; only this path needs it
            build_rig,
            load_scene_arg,
        )

        self.config = config or SessionConfig()
        if rig is None:
            if self.config.hardware is not None:
                if self.config.scene is None:
                    raise ConfigError("--hardware needs --scene FILE: the scene file describing the real table, "
                                      "its objects, regions and people (what commands refer to)")
                scene = load_scene_arg(self.config.scene)  # checked before any device is opened
                rig = build_rig("hardware", hardware_config=self.config.hardware)
                if rig.scene is None:
                    rig.scene = scene
            else:
                scene = load_scene_arg(self.config.scene)
                _, rig = build_sim_rig(SimRigSettings(seed=self.config.seed, perception=self.config.perception,
                                                     arm=self.config.arm),
                                       scene=scene)
        if rig.scene is None:
            raise ConfigError("the TUI needs a rig with a scene (the table, objects and regions to draw)")
        self.rig = rig
        self.parser = get_parser(self.config.parser, **self.config.parser_options)
        self._listener: Listener | None = None
        self._cancel = CancelToken()
        self._wake = threading.Event()  # set by stop(): ends a pacing wait at once
        self._lock = threading.Lock()
        self._rig_owner = threading.RLock()  # held by the thread running a task for its whole length
        self._last_telemetry = -math.inf
        self._pace: tuple[float, float] | None = None
        self.running = False
        self.stopped_reason = ""
        self._closed = False
        self.executor = TaskExecutor(rig, ExecutorConfig(skill=self.config.skill, max_attempts=self.config.max_attempts),
                                     self._dispatch)
        # resolve the skill now (in the builder's thread): loading checkpoints can take seconds, and an
        # unusable one should fail here rather than at the first command
        self._skill_name = self.executor.skill.name
        self.layout: Layout | None = None
        if self.config.layout is not None:  # checked before the rig connects
            self.load_layout(self.config.layout)
        self.rig.connect()

    # ------------------------------------------------------------------ facts
    @property
    def scene(self) -> Scene:
        assert self.rig.scene is not None
        return self.rig.scene

    @property
    def mode(self) -> str:
        """``sim`` or ``hardware``."""
        return self.rig.mode

    @property
    def confirm_required(self) -> bool:
        """Parsed goals need a confirmation before they run: always on hardware, by setting in sim."""
        return self.mode == "hardware" or self.config.confirm_in_sim

    @property
    def skill_name(self) -> str:
        """The skill that moves the objects (resolved when the session was built)."""
        return self._skill_name

    # ------------------------------------------------------------------ commands
    def parse(self, text: str) -> GoalSet:
        """Goals for ``text`` against the tracked poses; ClarificationError (nothing moves) otherwise."""
        image = None
        if self.parser.takes_images and self.rig.cameras:
            cam = self.rig.cameras.get("elbow") or next(iter(self.rig.cameras.values()))
            image = cam.capture_color()
        return parse_command(text, self.executor.scene_state(), self.parser, image)

    def load_layout(self, path: str | Path) -> Layout:
        """Load and check a layout file against this rig's scene (LayoutError / ConfigError otherwise)."""
        layout = load_layout(Path(path))
        if set(layout.scene.object_names) != set(self.scene.object_names):
            raise ConfigError(f"layout {path}: its scene {layout.scene.name!r} has objects {layout.scene.object_names}; "
                              f"this session's scene {self.scene.name!r} has {self.scene.object_names} "
                              "(start the TUI with --scene matching the layout)")
        self.layout = layout
        return layout

    def run_goals(self, goals: GoalSet | list, listener: Listener | None = None) -> TaskReport:
        """Execute goals (blocking: call from a worker). Events and telemetry go to ``listener``."""
        return self._run(lambda: self.executor.run(list(goals.goals if isinstance(goals, GoalSet) else goals)),
                         listener)

    def tidy(self, layout: Layout | None = None, listener: Listener | None = None) -> TaskReport:
        """Tidy to ``layout`` (default: the loaded one), blocking."""
        from tasks import tidy as run_tidy  # lazy: tasks takes about 0.9 s to import; only this path needs it

        lay = layout or self.layout
        if lay is None:
            raise ConfigError("no layout loaded; load one with ':layout PATH' (e.g. tasks/data/desk_tidy.yaml)")
        return self._run(lambda: run_tidy(self.rig, lay, executor=self.executor), listener)

    def _run(self, body: Callable[[], TaskReport], listener: Listener | None) -> TaskReport:
        with self._lock:
            if self.running:
                raise ConfigError("a task is already running; stop it first")
            if self.stopped_reason:
                if self.mode == "hardware":
                    raise SafetyError(f"the robot is stopped ({self.stopped_reason}); type ':clear' once it is "
                                      "safe to move again")
                self.clear_stop()
            self.running = True
            self._cancel = CancelToken()
            self._wake.clear()
            self.executor.cancel = self._cancel
            self._listener = listener
            self._last_telemetry = -math.inf
            self._pace = (self.rig.clock.now(), time.perf_counter())
        try:
            with self._rig_owner:
                return body()
        finally:
            with self._lock:
                self.running = False
                self._listener = None
            if listener is not None:
                listener(Telemetry(self.snapshot()))

    def stop(self, reason: str = "stop key pressed") -> bool:
        """Halt motion now (any thread): cancel the running task and stop arm and hand. True if a task ran."""
        was_running = self.running
        self._cancel.cancel(reason)
        self._wake.set()
        monitor = getattr(self.rig, "monitor", None)  # behind the safety layer: latch (and log) its e-stop first
        if monitor is not None:
            monitor.emergency_stop(reason)
        self.rig.stop(reason)
        self.stopped_reason = reason
        return was_running

    def clear_stop(self) -> None:
        """Release the latched stop (the next command may move the robot again)."""
        self.rig.clear_stop()
        self.stopped_reason = ""

    # ------------------------------------------------------------------ state
    def idle_snapshot(self) -> Snapshot | None:
        """:meth:`snapshot` unless a task owns the rig right now (then None: its telemetry shows the state).

        Safe from any thread; the app calls it from a worker so a slow device read never blocks the screen."""
        if not self._rig_owner.acquire(blocking=False):
            return None
        try:
            return None if self.running else self.snapshot()
        finally:
            self._rig_owner.release()

    def snapshot(self) -> Snapshot:
        """Tracked poses, the wrist's (x, y) and the tactile summary, read now (call from the thread that
        owns the rig: the worker while a task runs, the UI thread otherwise)."""
        frame = self.rig.tracker.read()
        poses, lost = {}, []
        for name in self.scene.object_names:
            obj = frame[name]
            poses[name] = obj.pose2d
            if obj.lost:
                lost.append(name)
        hand_xy = None
        try:
            p = self.rig.arm.read_state().wrist_pose.position
            hand_xy = (float(p[0]), float(p[1]))
        except Exception:  # noqa: BLE001 - an arm that cannot report its pose just is not drawn
            hand_xy = None
        try:
            touches = summarize_tactile(self.rig.tactile.read())
        except Exception:  # noqa: BLE001 - a stale or failed tactile read shows an empty panel
            touches = []
        return Snapshot(poses, hand_xy, touches, float(self.rig.clock.now()), tuple(lost))

    def _dispatch(self, event: TaskEvent) -> None:
        """Executor events (worker thread): forward, pace the simulation, add throttled telemetry."""
        listener = self._listener
        step = event.kind == "skill" and event.skill_event is not None and event.skill_event.kind == "step"
        if listener is not None and not step:
            listener(event)
        if not step:
            return
        if self.mode == "sim" and self.config.sim_speed > 0 and self._pace is not None:
            sim0, wall0 = self._pace
            ahead = (self.rig.clock.now() - sim0) / self.config.sim_speed - (time.perf_counter() - wall0)
            if ahead > 0:
                self._wake.wait(min(ahead, 0.5))
        now = time.perf_counter()
        if listener is not None and now - self._last_telemetry >= 1.0 / self.config.telemetry_hz:
            self._last_telemetry = now
            phase = str(event.skill_event.data.get("phase", "")) if event.skill_event else ""
            listener(Telemetry(self.snapshot(), phase))

    def close(self, wait_s: float = 5.0) -> None:
        """Stop a running task (waiting up to ``wait_s`` for it to wind down) and close the rig; idempotent."""
        if self._closed:
            return
        if self.running:
            self.stop("TUI closed")
            deadline = time.perf_counter() + wait_s
            while self.running and time.perf_counter() < deadline:
                time.sleep(0.01)
        self._closed = True
        self.rig.close()

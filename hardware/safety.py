"""Safety layer around any arm and hand: limits, stale-sensor watchdog, emergency stop.

:func:`make_safe_rig` wraps a :class:`~hardware.rig.Rig` (simulated or real) so that

* **limits** are enforced on every command, ``mode="clamp"`` (the command is clamped, the clamp is
  reported) or ``mode="refuse"`` (:class:`~hardware.errors.SafetyError`, nothing moves): the wrist
  target must lie in the workspace box and may move at most ``max_wrist_speed_m_s * dt`` (and
  ``max_wrist_angular_speed_rad_s * dt``) from the previous target, ``dt`` the time since that target
  (at most ``max_step_horizon_s``); joint targets must lie in the joint limits and move at most
  ``max_joint_speed_rad_s * dt``. Non-finite commands are always refused.
* a **watchdog** (:class:`SafetyMonitor`) polls the arm, hand, tactile and tracker every
  ``poll_period_s``; when the newest data of any of them is older than ``stale_after_s`` (100 ms), or
  its read fails, arm and hand are stopped (they hold their measured pose; the stop latches until
  ``rig.clear_stop()``). In simulation the wrapped clock polls between physics chunks of
  ``poll_period_s``; on hardware :meth:`SafetyMonitor.start` runs the polls in a thread.
* an **emergency stop** latches from anywhere: :meth:`SafetyMonitor.emergency_stop` in-process (the
  TUI) or :func:`trigger_estop` on the latch file (``dexmove hw stop``, another process); every poll
  checks the file.

Every clamp, refusal and stop is a :class:`SafetyEvent` in :attr:`SafetyMonitor.events`.
"""

from __future__ import annotations

import logging
import math
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from . import allegro
from .control import CONTROL_PERIOD_S
from .errors import ConfigError, DexMoveError, SafetyError
from .estop import clear_estop, read_estop, trigger_estop
from .geometry import Pose3D, axis_angle_to_quat, quat_conj, quat_mul, quat_to_axis_angle
from .interfaces import Arm, Clock, Hand, ObjectTracker, TactileSensor
from .interfaces.arm import ArmLimits, WorkspaceBounds
from .interfaces.base import stamp_problem
from .rig import Rig
from .types import ArmState, HandState, TactileFrame, TrackerFrame

__all__ = ["SafeArm", "SafeClock", "SafeHand", "SafeRig", "SafetyConfig", "SafetyEvent", "SafetyLog", "SafetyMonitor",
           "WatchedTactile", "WatchedTracker", "clear_estop", "default_sources", "make_safe_rig", "read_estop",
           "trigger_estop"]

logger = logging.getLogger(__name__)

LimitMode = Literal["clamp", "refuse"]
EventKind = Literal["clamped", "refused", "stale", "estop", "stopped"]


@dataclass(frozen=True)
class SafetyConfig:
    """Limits and watchdog settings (metres, radians, seconds)."""

    workspace: WorkspaceBounds = field(default_factory=WorkspaceBounds)
    max_wrist_speed_m_s: float = 0.25
    max_wrist_angular_speed_rad_s: float = 1.5
    joint_lower_rad: tuple[float, ...] = tuple(allegro.JOINT_LOWER_RAD)
    joint_upper_rad: tuple[float, ...] = tuple(allegro.JOINT_UPPER_RAD)
    max_joint_speed_rad_s: float = allegro.MAX_JOINT_SPEED_RAD_S
    mode: LimitMode = "clamp"
    stale_after_s: float = 0.1
    """Sensor data older than this stops arm and hand (100 ms)."""
    poll_period_s: float = 0.01
    max_step_horizon_s: float = 0.1
    """A command after a longer pause may move as far as this much time at full speed allows."""
    first_step_horizon_s: float = CONTROL_PERIOD_S
    estop_file: Path | None = None
    """Latch file checked on every poll (``dexmove hw stop`` writes it); None: in-process stop only."""
    machine_estop_file: Path | None = None
    """A second latch checked on every poll: the machine-wide one (:data:`hardware.estop.MACHINE_ESTOP_FILE`)
    that ``dexmove hw stop`` sets when the rig's own cannot be written; hardware rigs watch it, sim rigs don't."""

    def __post_init__(self) -> None:
        for name in ("max_wrist_speed_m_s", "max_wrist_angular_speed_rad_s", "max_joint_speed_rad_s",
                     "stale_after_s", "poll_period_s", "max_step_horizon_s", "first_step_horizon_s"):
            if not 0 < getattr(self, name) < math.inf:  # NaN fails too
                raise ConfigError(f"SafetyConfig.{name} must be > 0 and finite, got {getattr(self, name)}")
        if self.mode not in ("clamp", "refuse"):
            raise ConfigError(f"SafetyConfig.mode must be 'clamp' or 'refuse', got {self.mode!r}")
        if not isinstance(self.workspace, WorkspaceBounds):
            raise ConfigError(f"SafetyConfig.workspace must be a WorkspaceBounds, got {self.workspace!r}")
        self.workspace.validate("SafetyConfig.workspace")  # finite, lower < upper: a limit cannot be switched off
        lo, hi = np.asarray(self.joint_lower_rad, float), np.asarray(self.joint_upper_rad, float)
        if lo.shape != hi.shape or not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo < hi)):
            raise ConfigError(f"SafetyConfig joint limits must be finite with lower < upper, got {lo.tolist()} .. "
                              f"{hi.tolist()}")


@dataclass(frozen=True)
class SafetyEvent:
    stamp_s: float
    device: str
    kind: EventKind
    message: str


class SafetyLog:
    """Thread-safe list of events; ``listeners`` are called with each new event (the TUI subscribes)."""

    def __init__(self) -> None:
        self._events: list[SafetyEvent] = []
        self._lock = threading.Lock()
        self.listeners: list[Callable[[SafetyEvent], None]] = []

    def add(self, event: SafetyEvent) -> None:
        with self._lock:
            self._events.append(event)
        # a clamp is routine (debug); a refusal, a stale sensor, an e-stop or a stop is worth a warning
        logger.log(logging.DEBUG if event.kind == "clamped" else logging.WARNING, "safety %s (%s): %s",
                   event.kind, event.device, event.message)
        for cb in list(self.listeners):
            cb(event)

    def __call__(self, kind: EventKind | None = None) -> list[SafetyEvent]:
        with self._lock:
            return [e for e in self._events if kind is None or e.kind == kind]


# ---------------------------------------------------------------------- wrapped actuators
def _slerp_towards(q0: np.ndarray, q1: np.ndarray, max_angle: float) -> tuple[np.ndarray, float]:
    """q1, or the rotation ``max_angle`` from q0 towards it; and the full angle (rad)."""
    rotvec = quat_to_axis_angle(quat_mul(q1, quat_conj(q0)))
    ang = float(np.linalg.norm(rotvec))
    if ang <= max_angle:
        return np.asarray(q1, float), ang
    return quat_mul(axis_angle_to_quat(rotvec * (max_angle / ang)), q0), ang


class _Guard:
    """What :class:`SafeArm` and :class:`SafeHand` share: the lifecycle and stop are passed to the wrapped
    device, and every clamp or refusal is logged (a refusal raises :class:`SafetyError`)."""

    inner: Arm | Hand
    clock: Clock
    log: SafetyLog
    _noun: str = "device"
    _last = None
    _stop_reason: str

    def _connect(self) -> None:
        self.inner.connect()
        self._last = None

    def _close(self) -> None:
        self.inner.close()

    def _halt(self) -> None:
        self.inner.stop(self._stop_reason or "stop requested")
        self._last = None

    def clear_stop(self) -> None:
        self.inner.clear_stop()
        super().clear_stop()  # type: ignore[misc] - the Actuator base of the concrete class

    def _report(self, kind: EventKind, message: str) -> None:
        self.log.add(SafetyEvent(self.clock.now(), self.inner.name, kind, message))
        if kind == "refused":
            raise SafetyError(f"{self.inner.name}: {message}; command refused, the {self._noun} did not move")


class SafeArm(_Guard, Arm):
    """An :class:`Arm` whose commands pass the workspace and speed checks of :class:`SafetyConfig`."""

    _noun = "arm"

    def __init__(self, inner: Arm, config: SafetyConfig, clock: Clock, log: SafetyLog):
        super().__init__(f"safe({inner.name})", config.workspace,
                         ArmLimits(config.max_wrist_speed_m_s, config.max_wrist_angular_speed_rad_s))
        self.inner, self.config, self.clock, self.log = inner, config, clock, log
        self._last: tuple[float, Pose3D] | None = None


    def command_wrist_pose(self, pose: Pose3D) -> Pose3D:
        self.require_ready()
        cfg, now = self.config, self.clock.now()
        p, q = np.asarray(pose.position, float), np.asarray(pose.quat, float)
        if not np.all(np.isfinite(p)) or not np.all(np.isfinite(q)):
            self._report("refused", f"wrist target {p.tolist()} is not finite")
        lo, hi = np.asarray(cfg.workspace.lower_m), np.asarray(cfg.workspace.upper_m)
        if np.any(p < lo) or np.any(p > hi):
            axes = [f"{a}={v:.3f} m not in [{lo[i]:.3f}, {hi[i]:.3f}]" for i, (a, v) in enumerate(zip("xyz", p, strict=True))
                    if not lo[i] <= v <= hi[i]]
            self._report("refused" if cfg.mode == "refuse" else "clamped",
                         f"wrist target outside the workspace ({'; '.join(axes)})")
            p = np.clip(p, lo, hi)
        if self._last is None:
            ref, dt = self.inner.read_state().wrist_pose, cfg.first_step_horizon_s
        else:
            ref, dt = self._last[1], min(max(now - self._last[0], 0.0), cfg.max_step_horizon_s)
        max_d, max_a = cfg.max_wrist_speed_m_s * dt, cfg.max_wrist_angular_speed_rad_s * dt
        d = float(np.linalg.norm(p - ref.position))
        q_new, ang = _slerp_towards(ref.quat, q, max_a)
        if d > max_d + 1e-9 or ang > max_a + 1e-9:
            self._report("refused" if cfg.mode == "refuse" else "clamped",
                         f"wrist step {d * 1e3:.1f} mm / {math.degrees(ang):.1f} deg in {dt * 1e3:.0f} ms exceeds "
                         f"{cfg.max_wrist_speed_m_s:.2f} m/s / {math.degrees(cfg.max_wrist_angular_speed_rad_s):.0f} deg/s")
            if d > max_d:
                p = ref.position + (p - ref.position) * (max_d / d)
        applied = self.inner.command_wrist_pose(Pose3D(p, q_new))
        self._last = (now, applied)
        return applied

    @property
    def last_command_s(self) -> float:
        """Clock time of the newest accepted command (-inf before the first)."""
        return self._last[0] if self._last is not None else -math.inf

    def _command(self, pose: Pose3D) -> Pose3D:  # command_wrist_pose is overridden whole
        return self.inner.command_wrist_pose(pose)

    def reachable(self, pose: Pose3D) -> bool:
        return super().reachable(pose) and self.inner.reachable(pose)

    def can_follow(self, path: Sequence[Pose3D]) -> bool:
        return super().can_follow(path) and self.inner.can_follow(path)

    def read_state(self) -> ArmState:
        return self.inner.read_state()


class SafeHand(_Guard, Hand):
    """A :class:`Hand` whose targets pass the joint-limit and joint-speed checks of :class:`SafetyConfig`."""

    _noun = "hand"

    def __init__(self, inner: Hand, config: SafetyConfig, clock: Clock, log: SafetyLog):
        super().__init__(f"safe({inner.name})", np.asarray(config.joint_lower_rad), np.asarray(config.joint_upper_rad),
                         config.max_joint_speed_rad_s)
        self.inner, self.config, self.clock, self.log = inner, config, clock, log
        self._last: tuple[float, np.ndarray] | None = None


    def command_positions(self, targets_rad: np.ndarray) -> np.ndarray:
        self.require_ready()
        cfg, now = self.config, self.clock.now()
        q = np.asarray(targets_rad, dtype=float)
        if q.shape != (self.num_joints,):
            self._report("refused", f"expected {self.num_joints} joint targets, got shape {q.shape}")
        if not np.all(np.isfinite(q)):
            self._report("refused", f"non-finite targets for {[self.joint_names[i] for i in np.flatnonzero(~np.isfinite(q))]}")
        out = np.flatnonzero((q < self.lower_rad) | (q > self.upper_rad))
        if out.size:
            names = ", ".join(f"{self.joint_names[i]}={q[i]:.2f}" for i in out)
            self._report("refused" if cfg.mode == "refuse" else "clamped", f"joint targets outside the limits ({names} rad)")
            q = np.clip(q, self.lower_rad, self.upper_rad)
        if self._last is None:
            ref, dt = self.inner.read_state().positions_rad, cfg.first_step_horizon_s
        else:
            ref, dt = self._last[1], min(max(now - self._last[0], 0.0), cfg.max_step_horizon_s)
        step = cfg.max_joint_speed_rad_s * dt
        fast = np.flatnonzero(np.abs(q - ref) > step + 1e-9)
        if fast.size:
            names = ", ".join(self.joint_names[i] for i in fast)
            self._report("refused" if cfg.mode == "refuse" else "clamped",
                         f"joint steps of {names} exceed {cfg.max_joint_speed_rad_s:.1f} rad/s over {dt * 1e3:.0f} ms")
            q = ref + np.clip(q - ref, -step, step)
        applied = self.inner.command_positions(q)
        self._last = (now, applied)
        return applied

    @property
    def last_command_s(self) -> float:
        return self._last[0] if self._last is not None else -math.inf

    def _command(self, targets_rad: np.ndarray) -> None:
        self.inner.command_positions(targets_rad)

    def read_state(self) -> HandState:
        return self.inner.read_state()


# ---------------------------------------------------------------------- watched sensors
class _Watched:
    """Records when the controller last read the sensor and the stamp it got (for passive watching)."""

    last_read_s: float = -math.inf  # monitor clock time of the newest read
    last_stamp_s: float = -math.inf

    def _record(self, stamp_s: float, now_s: float) -> None:
        self.last_read_s, self.last_stamp_s = now_s, stamp_s


class WatchedTactile(_Watched, TactileSensor):
    """A tactile sensor whose reads are recorded for the watchdog; everything else is delegated."""

    def __init__(self, inner: TactileSensor, clock: Clock):
        super().__init__(inner.name, inner.scales, inner.stale_after_s)
        self.inner, self.clock = inner, clock

    def _connect(self) -> None:
        self.inner.connect()

    def _close(self) -> None:
        self.inner.close()

    def read(self) -> TactileFrame:
        frame = self.inner.read()
        self._record(frame.stamp_s, self.clock.now())
        return frame

    def reset_reference(self) -> None:
        self.inner.reset_reference()


class WatchedTracker(_Watched, ObjectTracker):
    """An object tracker whose reads are recorded for the watchdog; everything else is delegated."""

    def __init__(self, inner: ObjectTracker, clock: Clock):
        super().__init__(inner.name, inner.stale_after_s)
        self.inner, self.clock = inner, clock

    @property
    def object_names(self) -> tuple[str, ...]:
        return self.inner.object_names

    @property
    def viewpoints_m(self) -> np.ndarray:
        return self.inner.viewpoints_m

    def _connect(self) -> None:
        self.inner.connect()

    def _close(self) -> None:
        self.inner.close()

    def read(self) -> TrackerFrame:
        frame = self.inner.read()
        self._record(frame.stamp_s, self.clock.now())
        return frame


# ---------------------------------------------------------------------- watchdog
class SafetyMonitor:
    """Polls the rig's sensors and the emergency-stop latch; stops arm and hand on stale data.

    ``sources`` maps a name to a callable returning the newest observation's ``stamp_s`` (or raising); each
    poll calls them. ``passive`` sensors are not read by the monitor (a camera-based read is costly and
    belongs to the controller): while the arm or hand is being commanded (a command within the last
    ``stale_after_s``), each one the controller has read during that activity must have data younger than
    ``stale_after_s``.
    """

    def __init__(self, arm: Arm, hand: Hand, sources: dict[str, Callable[[], float]], clock: Clock,
                 config: SafetyConfig, log: SafetyLog | None = None, passive: dict[str, _Watched] | None = None):
        self.arm, self.hand, self.sources, self.clock, self.config = arm, hand, sources, clock, config
        self.passive = dict(passive or {})
        self._active_since = math.inf
        self._stop_lock = threading.Lock()
        self.log = log or SafetyLog()
        self.enabled = True
        self.stop_reason = ""
        self._thread: threading.Thread | None = None
        self._halt = threading.Event()

    @property
    def events(self) -> list[SafetyEvent]:
        return self.log()

    def _stop(self, kind: EventKind, device: str, reason: str) -> None:
        with self._stop_lock:  # the polling thread and a caller's clock may both get here
            if self.arm.stopped and self.hand.stopped:
                return
            self._stop_locked(kind, device, reason)

    def _stop_locked(self, kind: EventKind, device: str, reason: str) -> None:
        self.stop_reason = reason
        self.log.add(SafetyEvent(self.clock.now(), device, kind, reason))
        for actuator in (self.arm, self.hand):
            try:
                actuator.stop(reason)
            except DexMoveError as e:  # keep stopping the other one
                self.log.add(SafetyEvent(self.clock.now(), actuator.name, "stopped", f"stop failed: {e}"))

    def emergency_stop(self, reason: str = "emergency stop") -> None:
        """Stop arm and hand now (latched); callable from any thread (TUI, signal handler)."""
        self._stop("estop", "operator", reason)

    def poll(self) -> bool:
        """One check; True if everything is fresh (and nothing was stopped by this poll)."""
        if not self.enabled or not (self.arm.is_connected and self.hand.is_connected):
            return True
        for latch_file in (self.config.estop_file, self.config.machine_estop_file):
            if latch_file is not None and (latch := read_estop(latch_file)) is not None:
                self._stop("estop", "estop-file", f"emergency stop ({latch.get('reason', '?')}) from {latch_file}")
                return False
        now, limit = self.clock.now(), self.config.stale_after_s
        for name, read_stamp in self.sources.items():
            try:
                stamp = read_stamp()
            except DexMoveError as e:
                self._stop("stale", name, f"watchdog: {name} failed: {e}; holding and stopped")
                return False
            problem = stamp_problem(stamp, now, limit)
            if problem is not None:
                self._stop("stale", name, f"watchdog: {name} {problem}; holding and stopped")
                return False
        last_cmd = max(getattr(self.arm, "last_command_s", -math.inf), getattr(self.hand, "last_command_s", -math.inf))
        if now - last_cmd > self.config.stale_after_s:
            self._active_since = math.inf
            return True
        self._active_since = min(self._active_since, last_cmd)
        for name, w in self.passive.items():
            if w.last_read_s < self._active_since:
                continue
            problem = stamp_problem(w.last_stamp_s, now, limit)
            if problem is not None:
                self._stop("stale", name, f"watchdog: {name} {problem} while moving; holding and stopped")
                return False
        return True

    def start(self) -> None:
        """Poll in a background thread (real time; hardware rigs)."""
        if self._thread is not None:
            return
        self._halt.clear()
        self._thread = threading.Thread(target=self._run, name="safety-monitor", daemon=True)
        self._thread.start()

    def stop_thread(self) -> None:
        self._halt.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
            self._thread = None

    def _run(self) -> None:
        while not self._halt.wait(self.config.poll_period_s):
            try:
                self.poll()
            except Exception as e:  # noqa: BLE001 - the watchdog must not die silently
                self._stop("stale", "safety-monitor", f"watchdog error {type(e).__name__}: {e}")


class SafeClock(Clock):
    """A clock that runs the watchdog while time passes: :meth:`sleep` advances in ``poll_period_s`` chunks
    and polls after each (the simulated rig's clock steps the physics, so this is where sim is watched)."""

    def __init__(self, inner: Clock, monitor: SafetyMonitor):
        self.inner, self.monitor = inner, monitor

    def now(self) -> float:
        return self.inner.now()

    def sleep(self, duration_s: float) -> None:
        if duration_s < 0:
            raise ValueError(f"cannot sleep a negative duration ({duration_s} s)")
        end = self.inner.now() + duration_s
        chunk = self.monitor.config.poll_period_s
        while (left := end - self.inner.now()) > 1e-9:
            before = self.inner.now()
            self.inner.sleep(min(chunk, left))
            self.monitor.poll()
            if self.inner.now() <= before:  # the inner clock cannot advance by less than one step
                break


def default_sources(rig: Rig) -> dict[str, Callable[[], float]]:
    """Arm, hand, tactile and tracker freshness (cameras are not polled: a capture costs a frame)."""
    return {
        rig.arm.name: lambda: rig.arm.read_state().stamp_s,
        rig.hand.name: lambda: rig.hand.read_state().stamp_s,
        rig.tactile.name: lambda: rig.tactile.read().stamp_s,
        rig.tracker.name: lambda: rig.tracker.read().stamp_s,
    }


@dataclass
class SafeRig(Rig):
    """A :class:`Rig` whose arm and hand are wrapped and watched; ``monitor`` is its :class:`SafetyMonitor`.

    With ``realtime`` (hardware), :meth:`connect` starts the monitor's polling thread and :meth:`close`
    ends it; otherwise the wrapped clock polls while simulated time passes.
    """

    monitor: SafetyMonitor | None = None
    realtime: bool = False

    def connect(self) -> None:
        super().connect()
        if self.realtime and self.monitor is not None:
            self.monitor.start()

    def close(self) -> None:
        if self.monitor is not None:
            self.monitor.stop_thread()
        super().close()


def make_safe_rig(rig: Rig, config: SafetyConfig | None = None,
                  sources: dict[str, Callable[[], float]] | None = None, realtime: bool = False) -> SafeRig:
    """``rig`` with :class:`SafeArm`, :class:`SafeHand`, a watchdog clock and its monitor (``.monitor``).

    Simulation (``realtime`` False): the monitor reads arm, hand, tactile and tracker on every poll
    (:func:`default_sources`). Hardware (``realtime``): it polls in a thread while connected, reads the
    arm and hand, and watches tactile and tracker passively (:class:`WatchedTactile`, :class:`WatchedTracker`).
    """
    config = config or SafetyConfig()
    log = SafetyLog()
    arm, hand = SafeArm(rig.arm, config, rig.clock, log), SafeHand(rig.hand, config, rig.clock, log)
    tactile, tracker, passive = rig.tactile, rig.tracker, {}
    if realtime:
        tactile, tracker = WatchedTactile(rig.tactile, rig.clock), WatchedTracker(rig.tracker, rig.clock)
        passive = {tactile.name: tactile, tracker.name: tracker}
        if sources is None:
            sources = {arm.inner.name: lambda: arm.read_state().stamp_s, hand.inner.name: lambda: hand.read_state().stamp_s}
    monitor = SafetyMonitor(arm, hand, sources if sources is not None else default_sources(rig), rig.clock, config, log,
                            passive)
    return SafeRig(arm=arm, hand=hand, tactile=tactile, tracker=tracker, clock=SafeClock(rig.clock, monitor),
                   cameras=dict(rig.cameras), mode=rig.mode, scene=rig.scene, perception=rig.perception,
                   monitor=monitor, realtime=realtime)

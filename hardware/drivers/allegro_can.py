"""Allegro Hand V4 driver over CAN (python-can): init sequence, 333 Hz PD loop, faults, clean shutdown.

**Threads.** :meth:`AllegroCanHand.connect` runs the stock init sequence (flush, SYSTEM_OFF, query
HAND_INFO and SERIAL, SET_PERIOD {3 ms, 0, 0}, SYSTEM_ON, wait for the first joint state) and starts one
control thread. The hand streams the four FINGER_POSE frames every ``period_ms``; whenever all four
have arrived (mask 0x0F) the thread computes a PD law in PWM counts and sends the four SET_TORQUE frames:

    pwm = Kp * (q_setpoint - q) - Kd * qdot_filtered,   clamped to allegro.MAX_PWM_COUNTS

with the stock gains (Kp 4000 counts/rad, Kd 150-300 counts s/rad). ``q_setpoint`` moves towards the
commanded target at no more than ``max_speed_rad_s``. Velocity is a finite difference of the positions
low-pass filtered as in the ROS node (``pf = 0.6 pf + 0.198 (q_prev + q)``).

**Faults** (each zeroes the torques and latches the stop; :meth:`clear_stop` re-arms and the
condition is re-checked): no complete joint state for ``stale_after_s`` (silent bus, dropped frames),
a HAND_INFO status fault bit, a temperature above ``max_temperature_c``, a joint reading outside its
limits by more than ``out_of_range_margin_rad``. Malformed frames are counted in :attr:`stats`.

:meth:`close` stops the thread, zeroes the torques, sends SET_PERIOD 0 and SYSTEM_OFF, and shuts the
bus down. The thread also ends on interpreter exit (daemon) so a crashed caller does not hang.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field

import can
import numpy as np

from .. import allegro
from ..errors import ConfigError, DeviceError, StaleSensorError
from ..interfaces import Hand
from ..interfaces.base import stamp_problem
from ..types import HandState
from . import allegro_protocol as proto
from .allegro_protocol import Cmd
from .limits import MAX_KD_PWM_S_PER_RAD, MAX_KP_PWM_PER_RAD, MAX_ZERO_OFFSET_DEG

_KD_DEFAULT = (150, 200, 150, 150) * 3 + (300, 200, 200, 150)


@dataclass(frozen=True)
class AllegroCanConfig:
    """Bus, gains and fault thresholds of the Allegro V4 driver."""

    interface: str = "socketcan"
    """python-can interface: ``socketcan``, ``pcan``, ``virtual`` (tests, with the firmware simulator)."""
    channel: str = "can0"
    bitrate: int = proto.BITRATE
    device_id: int = 0
    period_ms: int = 3
    """Position streaming period requested with SET_PERIOD (ms); 3 ms = 333 Hz."""
    kp_pwm_per_rad: tuple[float, ...] = (4000.0,) * 16
    kd_pwm_s_per_rad: tuple[float, ...] = tuple(float(v) for v in _KD_DEFAULT)
    zero_offsets_rad: tuple[float, ...] = (0.0,) * 16
    """Encoder zero offsets (16,) rad: joint angle = direction * reading - offset (see hardware.calibration)."""
    joint_directions: tuple[int, ...] = (1,) * 16
    """+1 or -1 per joint: the sign of both the encoder reading and the torque command."""
    max_speed_rad_s: float = allegro.MAX_JOINT_SPEED_RAD_S
    stale_after_s: float = 0.1
    init_timeout_s: float = 0.5
    status_poll_s: float = 0.2
    """HAND_INFO is queried this often for the status byte and temperature."""
    max_temperature_c: float = 65.0
    out_of_range_margin_rad: float = 0.35
    expected_hw_version: int = 4

    def __post_init__(self) -> None:
        for name in ("kp_pwm_per_rad", "kd_pwm_s_per_rad", "zero_offsets_rad", "joint_directions"):
            if len(getattr(self, name)) != allegro.NUM_JOINTS:
                raise ValueError(f"AllegroCanConfig.{name} needs {allegro.NUM_JOINTS} values, "
                                 f"got {len(getattr(self, name))}")
        if any(d not in (1, -1) for d in self.joint_directions):
            raise ValueError(f"AllegroCanConfig.joint_directions must be +1 or -1, got {self.joint_directions}")
        if not 1 <= self.period_ms <= 100:
            raise ValueError(f"AllegroCanConfig.period_ms must be in 1..100, got {self.period_ms}")
        for name, hi in (("kp_pwm_per_rad", MAX_KP_PWM_PER_RAD), ("kd_pwm_s_per_rad", MAX_KD_PWM_S_PER_RAD),
                         ("zero_offsets_rad", math.radians(MAX_ZERO_OFFSET_DEG))):
            low = 0.0 if name != "zero_offsets_rad" else -hi
            bad = [v for v in getattr(self, name) if not low <= v <= hi]  # NaN fails both comparisons
            if bad:
                raise ConfigError(f"AllegroCanConfig.{name} must be in {low:g} .. {hi:g} (see "
                                  f"hardware/drivers/limits.py), got {bad}")
        for name in ("max_speed_rad_s", "stale_after_s", "init_timeout_s", "status_poll_s", "max_temperature_c",
                     "out_of_range_margin_rad"):
            if not 0 < getattr(self, name) < math.inf:
                raise ConfigError(f"AllegroCanConfig.{name} must be > 0 and finite, got {getattr(self, name)}")
        if not self.channel.strip():
            raise ConfigError("AllegroCanConfig.channel must name the CAN channel (e.g. can0), got an empty text")


@dataclass
class AllegroStats:
    """Counters of the control thread (read them for diagnostics)."""

    cycles: int = 0
    dropped_cycles: int = 0
    """Cycles abandoned because a finger's frame repeated before all four arrived (a frame was lost)."""
    bad_frames: int = 0
    """Frames with a wrong length."""
    torque_frames_sent: int = 0
    status_polls: int = 0
    faults: list[str] = field(default_factory=list)


class AllegroCanHand(Hand):
    """The real Allegro Hand V4 (right) on a CAN bus; see the module docstring for the loop and faults."""

    def __init__(self, config: AllegroCanConfig | None = None, name: str = "allegro"):
        self.config = config or AllegroCanConfig()
        super().__init__(name, max_speed_rad_s=self.config.max_speed_rad_s)
        c = self.config
        self._kp = np.asarray(c.kp_pwm_per_rad, float)
        self._kd = np.asarray(c.kd_pwm_s_per_rad, float)
        self._dir = np.asarray(c.joint_directions, float)
        self._offset = np.asarray(c.zero_offsets_rad, float)
        self._dt = c.period_ms / 1000.0
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._halt_evt = threading.Event()
        self._bus = None
        self.info: proto.HandInfo | None = None
        self.serial: str = ""
        self.stats = AllegroStats()
        self._reset_state()

    def _reset_state(self) -> None:
        self._q = np.full(16, np.nan)
        self._q_filt = np.full(16, np.nan)
        self._qd = np.zeros(16)
        self._pwm = np.zeros(16)
        self._target = np.full(16, np.nan)
        self._setpoint = np.full(16, np.nan)
        self._stamp = -np.inf
        self._raw = np.zeros(16)
        self._mask = 0
        self._fault = ""
        self.temperatures_c = np.full(16, np.nan)

    # ------------------------------------------------------------------ lifecycle
    def _id(self, cmd: int) -> int:
        return proto.arbitration_id(cmd, self.config.device_id)

    def _send(self, cmd: int, data: bytes = b"", remote: bool = False) -> None:

        msg = can.Message(arbitration_id=self._id(cmd), data=data, is_extended_id=False, is_remote_frame=remote,
                          dlc=len(data) if not remote else 0)
        try:
            self._bus.send(msg, timeout=0.01)
        except can.CanError as e:
            raise DeviceError(f"Allegro {self.name!r}: CAN send failed on {self.config.interface}:"
                              f"{self.config.channel} ({e})") from e

    def _wait_for(self, cmd: int, what: str):
        deadline = time.monotonic() + self.config.init_timeout_s
        while (left := deadline - time.monotonic()) > 0:
            msg = self._bus.recv(timeout=left)
            if msg is not None and not msg.is_remote_frame and split_cmd(msg.arbitration_id) == cmd:
                return msg
        c = self.config
        raise DeviceError(
            f"Allegro {self.name!r}: no {what} reply on {c.interface}:{c.channel} within "
            f"{c.init_timeout_s * 1e3:.0f} ms (silent bus): check the hand's power, the CAN cable and "
            f"termination, the channel name and that the bitrate is {c.bitrate} bit/s"
        )

    def _connect(self) -> None:

        c = self.config
        try:
            self._bus = can.Bus(interface=c.interface, channel=c.channel, bitrate=c.bitrate)
        except (can.CanError, OSError, ValueError) as e:
            raise DeviceError(f"Allegro {self.name!r}: cannot open CAN {c.interface}:{c.channel} ({e}); for "
                              "socketcan run `sudo ip link set can0 type can bitrate 1000000 && sudo ip link set "
                              "up can0`") from e
        try:
            self._reset_state()
            self.stats = AllegroStats()
            self._init_sequence()
        except BaseException:
            self._bus.shutdown()
            self._bus = None
            raise
        self._halt_evt.clear()
        self._thread = threading.Thread(target=self._run, name=f"allegro-{self.name}", daemon=True)
        self._thread.start()

    def _init_sequence(self) -> None:
        while self._bus.recv(timeout=0.0) is not None:  # 1. flush
            pass
        self._send(Cmd.SYSTEM_OFF)  # 2.
        self._send(Cmd.HAND_INFO, remote=True)  # 3.
        info = proto.HandInfo.decode(self._wait_for(Cmd.HAND_INFO, "HAND_INFO").data)
        if info.hw_version != self.config.expected_hw_version:
            raise DeviceError(f"Allegro {self.name!r}: hardware version {info.hw_version}, expected "
                              f"{self.config.expected_hw_version} (V5 hands use other units; do not use this driver)")
        if not info.is_right:
            raise DeviceError(f"Allegro {self.name!r}: the hand reports it is a left hand (type "
                              f"{info.hand_type}); DexMove's joint limits are for the right hand")
        if info.faults:
            raise DeviceError(f"Allegro {self.name!r}: the hand reports faults at start-up: "
                              f"{proto.describe_faults(info.faults)} (status 0x{int(info.status):02x})")
        self.info = info
        self._send(Cmd.SERIAL, remote=True)  # 4.
        self.serial = bytes(self._wait_for(Cmd.SERIAL, "SERIAL").data).decode("ascii", "replace").strip("\x00 ")
        self._send(Cmd.SET_PERIOD, proto.encode_period(self.config.period_ms, 0, 0))  # 5.
        self._send(Cmd.SYSTEM_ON)  # 6.
        deadline = time.monotonic() + self.config.init_timeout_s
        while not np.all(np.isfinite(self._q)):  # 7. first complete joint state
            left = deadline - time.monotonic()
            if left <= 0:
                raise DeviceError(f"Allegro {self.name!r}: servo on, but no complete joint state (4 FINGER_POSE "
                                  f"frames) within {self.config.init_timeout_s * 1e3:.0f} ms")
            msg = self._bus.recv(timeout=left)
            if msg is not None:
                self._handle(msg, time.monotonic(), control=False)
        if self._fault:
            raise DeviceError(f"Allegro {self.name!r}: {self._fault}")
        self._target = self._q.copy()
        self._setpoint = self._q.copy()

    def _close(self) -> None:
        self._halt_evt.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
            self._thread = None
        if self._bus is None:
            return
        try:
            self._send_torques(np.zeros(16))
            self._send(Cmd.SET_PERIOD, proto.encode_period(0, 0, 0))
            self._send(Cmd.SYSTEM_OFF)
        except DeviceError:
            pass  # the bus is gone already; nothing left to stop
        finally:
            self._bus.shutdown()
            self._bus = None

    # ------------------------------------------------------------------ commands and state
    def _command(self, targets_rad: np.ndarray) -> None:
        with self._lock:
            self._target = np.asarray(targets_rad, float).copy()

    def _halt(self) -> None:
        with self._lock:
            if np.all(np.isfinite(self._q)):
                self._target = self._q.copy()
                self._setpoint = self._q.copy()

    def clear_stop(self) -> None:
        """Re-arm after a stop or a fault; the fault conditions are checked again on the next cycle."""
        with self._lock:
            self._fault = ""
            if np.all(np.isfinite(self._q)):
                self._target = self._q.copy()
                self._setpoint = self._q.copy()
        super().clear_stop()

    @property
    def fault(self) -> str:
        """Why the control loop zeroed the torques, or "" when it runs normally."""
        return self._fault

    def read_state(self) -> HandState:
        self.require_connected()
        with self._lock:
            stamp, q, qd = self._stamp, self._q.copy(), self._qd.copy()
            target, pwm = self._target.copy(), self._pwm.copy()
        problem = stamp_problem(stamp, time.monotonic(), self.config.stale_after_s)
        if problem is not None:
            raise StaleSensorError(f"Allegro {self.name!r}: newest joint {problem}"
                                   + (f"; fault: {self._fault}" if self._fault else ""))
        return HandState(stamp, q, qd, target, pwm / proto.PWM_PER_NM)

    # ------------------------------------------------------------------ control thread
    def _run(self) -> None:
        last_poll = time.monotonic()
        while not self._halt_evt.is_set():
            try:
                msg = self._bus.recv(timeout=0.005)
                now = time.monotonic()
                if msg is not None:
                    self._handle(msg, now, control=True)
                if not self._fault and now - self._stamp > self.config.stale_after_s:
                    self._trip(f"no complete joint state for {(now - self._stamp) * 1e3:.0f} ms (limit "
                               f"{self.config.stale_after_s * 1e3:.0f} ms): silent bus or dropped frames")
                if now - last_poll >= self.config.status_poll_s:
                    last_poll = now
                    self._send(Cmd.HAND_INFO, remote=True)
                    self.stats.status_polls += 1
            except Exception as e:  # noqa: BLE001 - a dying loop must leave the hand torque-free
                self._trip(f"control thread error: {type(e).__name__}: {e}")
                self._halt_evt.wait(0.05)

    def _trip(self, reason: str) -> None:
        """Fault: zero the torques, latch the stop."""
        first = not self._fault
        with self._lock:
            self._fault = reason
            self._pwm = np.zeros(16)
        if first:
            self.stats.faults.append(reason)
        self._stopped, self._stop_reason = True, f"fault: {reason}"
        try:
            self._send_torques(np.zeros(16))
        except DeviceError:
            pass

    def _send_torques(self, pwm: np.ndarray) -> None:
        wire = pwm * self._dir
        for f in range(allegro.NUM_FINGERS):
            self._send(Cmd.SET_TORQUE + f, proto.encode_torque(wire[4 * f:4 * f + 4]))
        self.stats.torque_frames_sent += 4

    def _handle(self, msg, now: float, control: bool) -> None:
        if msg.is_remote_frame:
            return
        cmd, dev = proto.split_id(msg.arbitration_id)
        if dev != self.config.device_id:
            return
        if Cmd.FINGER_POSE <= cmd < Cmd.FINGER_POSE + 4:
            self._on_pose(cmd - Cmd.FINGER_POSE, msg.data, now, control)
        elif cmd == Cmd.HAND_INFO:
            try:
                info = proto.HandInfo.decode(msg.data)
            except DeviceError:
                self.stats.bad_frames += 1
                return
            self.info = info
            if info.faults and not self._fault:
                self._trip(f"hand status fault: {proto.describe_faults(info.faults)} (status 0x{int(info.status):02x})")
            elif info.temperature_c > self.config.max_temperature_c and not self._fault:
                self._trip(f"hand temperature {info.temperature_c} C exceeds {self.config.max_temperature_c:.0f} C")
        elif Cmd.TEMPERATURE <= cmd < Cmd.TEMPERATURE + 4:
            try:
                t = proto.decode_temperatures(msg.data)
            except DeviceError:
                self.stats.bad_frames += 1
                return
            self.temperatures_c[4 * (cmd - Cmd.TEMPERATURE):4 * (cmd - Cmd.TEMPERATURE) + 4] = t

    def _on_pose(self, finger: int, data, now: float, control: bool) -> None:
        try:
            q4 = proto.decode_positions(data)
        except DeviceError:
            self.stats.bad_frames += 1
            return
        bit = 1 << finger
        if self._mask & bit:  # this finger again before the set was complete: a frame was lost
            self.stats.dropped_cycles += 1
            self._mask = 0
        self._raw[4 * finger:4 * finger + 4] = q4
        self._mask |= bit
        if self._mask != proto.ALL_FINGERS_MASK:
            return
        self._mask = 0
        q = self._dir * self._raw - self._offset
        m = self.config.out_of_range_margin_rad
        bad = np.flatnonzero((q < self.lower_rad - m) | (q > self.upper_rad + m))
        if bad.size:
            names = ", ".join(f"{self.joint_names[i]}={q[i]:.2f} rad" for i in bad)
            self._trip(f"joint reading out of range ({names}; limits +{m:.2f} rad margin): encoder or data fault")
            return
        self._update_state(q, now)
        if control and not self._fault:
            self._control_step()

    def _update_state(self, q: np.ndarray, now: float) -> None:
        with self._lock:
            prev, prev_f = self._q, self._q_filt
            if np.all(np.isfinite(prev)):
                q_f = 0.6 * prev_f + 0.198 * (prev + q)
                self._qd = (q_f - prev_f) / self._dt
            else:
                q_f = q.copy()
            self._q, self._q_filt, self._stamp = q, q_f, now
        self.stats.cycles += 1

    def _control_step(self) -> None:
        with self._lock:
            step = self.max_speed_rad_s * self._dt
            self._setpoint = self._setpoint + np.clip(self._target - self._setpoint, -step, step)
            pwm = self._kp * (self._setpoint - self._q) - self._kd * self._qd
            pwm = proto.clamp_pwm(pwm)
            self._pwm = pwm
        self._send_torques(pwm)


def split_cmd(arbitration_id: int) -> int:
    return proto.split_id(arbitration_id)[0]

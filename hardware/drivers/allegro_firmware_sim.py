"""A protocol-level simulator of the Allegro Hand V4 firmware, for tests and bench checks without a hand.

:class:`AllegroFirmwareSim` joins a python-can bus (``virtual`` by default: every VirtualBus on the same
channel in this process sees the others' frames) and behaves like the hand's firmware: it answers the
HAND_INFO, SERIAL and TEMPERATURE remote requests, obeys SYSTEM_ON / SYSTEM_OFF and SET_PERIOD, streams
the four FINGER_POSE frames every period while the servo is on, and turns SET_TORQUE frames into motion
through simple joint dynamics (per joint, semi-implicit Euler at 0.5 ms)::

    I qdd = pwm / 1200 - b qd,    hard stops at the joint limits + 0.1 rad

Fault injection (attributes, change them while it runs): ``silent`` (sends nothing), ``status_bits``
(ORed into HAND_INFO's status byte), ``temperature_c``, ``drop_prob`` (each pose frame lost with this
probability, seeded), ``drop_finger`` (that finger's frames are never sent), ``corrupt_joint`` (that
joint reads +32767 counts, about 2.9 rad), ``short_frames`` (pose frames carry 6 bytes).
"""

from __future__ import annotations

import threading
import time
from collections import deque
from dataclasses import dataclass

import can
import numpy as np

from .. import allegro
from . import allegro_protocol as proto
from .allegro_protocol import Cmd

_HARD_STOP_MARGIN_RAD = 0.1


@dataclass(frozen=True)
class FirmwareSimConfig:
    """Identity and joint dynamics of the simulated hand."""

    hw_version: int = 4
    fw_version: int = 0x0102
    serial: str = "SAH040S1"
    hand_type: int = 0
    temperature_c: int = 35
    inertia_kg_m2: float = 5.0e-3
    """Effective (reflected) inertia of each joint. With the stock gains (Kp 4000 counts/rad = 3.3 N m/rad,
    Kd 150-300 counts s/rad) the loop has a natural frequency of ~4 Hz and damping ratio 0.5-1, and
    tolerates tens of ms of scheduling delay on a loaded test machine."""
    damping_nm_s_rad: float = 0.02
    initial_positions_rad: tuple[float, ...] = tuple(allegro.HOME_POSE_RAD)
    seed: int = 0


class AllegroFirmwareSim:
    """The hand's side of the bus; ``start()`` / ``stop()`` (or a ``with`` block) run it in a thread."""

    def __init__(self, channel: str, config: FirmwareSimConfig | None = None, device_id: int = 0,
                 interface: str = "virtual"):
        self.config = config or FirmwareSimConfig()
        self.channel, self.interface, self.device_id = channel, interface, device_id
        self.positions_rad = np.asarray(self.config.initial_positions_rad, float).copy()
        self.velocities_rad_s = np.zeros(16)
        self.pwm = np.zeros(16)
        self.servo_on = False
        self.period_ms = 0
        self.silent = False
        self.status_bits = 0
        self.temperature_c = self.config.temperature_c
        self.drop_prob = 0.0
        self.drop_finger: int | None = None
        self.corrupt_joint: int | None = None
        self.short_frames = False
        self.torque_frames = 0
        self.pose_frames_sent = 0
        self.latencies_s: deque[float] = deque(maxlen=100_000)
        """Per control cycle: time from sending the last FINGER_POSE frame of a set to receiving the
        last finger's SET_TORQUE frame (the driver's reaction time, measured on this side of the bus)."""
        self._pose_set_sent_s = None
        self.received: list[int] = []
        """Command ids received, in order (for checking the init sequence)."""
        self._rng = np.random.default_rng(self.config.seed)
        self._lo = allegro.JOINT_LOWER_RAD - _HARD_STOP_MARGIN_RAD
        self._hi = allegro.JOINT_UPPER_RAD + _HARD_STOP_MARGIN_RAD
        self._lock = threading.Lock()
        self._halt = threading.Event()
        self._thread: threading.Thread | None = None
        self._bus = None

    def start(self) -> AllegroFirmwareSim:

        self._bus = can.Bus(interface=self.interface, channel=self.channel)
        self._halt.clear()
        self._thread = threading.Thread(target=self._run, name="allegro-firmware-sim", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._halt.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
            self._thread = None
        if self._bus is not None:
            self._bus.shutdown()
            self._bus = None

    def __enter__(self) -> AllegroFirmwareSim:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # ------------------------------------------------------------------
    def _send(self, cmd: int, data: bytes) -> None:

        if self.silent:
            return
        self._bus.send(can.Message(arbitration_id=proto.arbitration_id(cmd, self.device_id), data=data,
                                   is_extended_id=False))

    def _run(self) -> None:
        tick = 0.003
        next_t = time.monotonic() + tick
        while not self._halt.is_set():
            msg = self._bus.recv(timeout=max(0.0, next_t - time.monotonic()))
            if msg is not None:
                self._on_message(msg)
                continue
            now = time.monotonic()
            if now < next_t:
                continue
            streaming = self.servo_on and self.period_ms > 0
            tick = self.period_ms / 1000.0 if streaming else 0.003
            self._integrate(tick)
            if streaming:
                self._stream()
            next_t += tick
            if now - next_t > 0.05:  # fell far behind (loaded machine): resynchronise, do not burst
                next_t = now + tick

    def _on_message(self, msg) -> None:
        cmd, dev = proto.split_id(msg.arbitration_id)
        if dev != self.device_id:
            return
        self.received.append(cmd)
        if msg.is_remote_frame:
            if cmd == Cmd.HAND_INFO:
                status = (proto.Status.SERVO_ON if self.servo_on else 0) | self.status_bits
                info = proto.HandInfo(self.config.hw_version, self.config.fw_version, self.config.hand_type,
                                      int(self.temperature_c), proto.Status(status))
                self._send(Cmd.HAND_INFO, info.encode())
            elif cmd == Cmd.SERIAL:
                self._send(Cmd.SERIAL, self.config.serial.encode("ascii")[:8].ljust(8, b"\x00"))
            elif Cmd.TEMPERATURE <= cmd < Cmd.TEMPERATURE + 4:
                self._send(cmd, bytes([int(self.temperature_c)] * 4))
            elif Cmd.FINGER_POSE <= cmd < Cmd.FINGER_POSE + 4:
                self._send_pose(cmd - Cmd.FINGER_POSE)
            return
        if cmd == Cmd.SYSTEM_ON:
            self.servo_on = True
        elif cmd == Cmd.SYSTEM_OFF:
            self.servo_on = False
            with self._lock:
                self.pwm[:] = 0.0
        elif cmd == Cmd.SET_PERIOD:
            self.period_ms = proto.decode_period(msg.data)[0]
        elif Cmd.SET_TORQUE <= cmd < Cmd.SET_TORQUE + 4 and len(msg.data) == 8:
            f = cmd - Cmd.SET_TORQUE
            self.torque_frames += 1
            if f == 3 and self._pose_set_sent_s is not None:
                self.latencies_s.append(time.monotonic() - self._pose_set_sent_s)
                self._pose_set_sent_s = None
            if self.servo_on:
                with self._lock:
                    self.pwm[4 * f:4 * f + 4] = proto.clamp_pwm(proto.decode_torque(msg.data),
                                                                allegro.MAX_PWM_COUNTS[4 * f:4 * f + 4])

    def _integrate(self, duration_s: float) -> None:
        c = self.config
        n = max(1, int(round(duration_s / 0.0005)))
        h = duration_s / n
        with self._lock:
            tau = self.pwm / proto.PWM_PER_NM if self.servo_on else np.zeros(16)
            q, qd = self.positions_rad, self.velocities_rad_s
            for _ in range(n):
                qd = qd + h * (tau - c.damping_nm_s_rad * qd) / c.inertia_kg_m2
                q = q + h * qd
                hit = (q < self._lo) | (q > self._hi)
                q = np.clip(q, self._lo, self._hi)
                qd = np.where(hit, 0.0, qd)
            self.positions_rad, self.velocities_rad_s = q, qd

    def _stream(self) -> None:
        for f in range(allegro.NUM_FINGERS):
            if f == self.drop_finger or (self.drop_prob > 0 and self._rng.random() < self.drop_prob):
                continue
            self._send_pose(f)
        self._pose_set_sent_s = time.monotonic()

    def _send_pose(self, f: int) -> None:
        with self._lock:
            q4 = self.positions_rad[4 * f:4 * f + 4].copy()
        data = bytearray(proto.encode_positions(q4))
        if self.corrupt_joint is not None and self.corrupt_joint // 4 == f:
            k = 2 * (self.corrupt_joint % 4)
            data[k:k + 2] = (32767).to_bytes(2, "little", signed=True)
        self._send(Cmd.FINGER_POSE + f, bytes(data[:6] if self.short_frames else data))
        self.pose_frames_sent += 1

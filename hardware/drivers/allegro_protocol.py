"""Allegro Hand V4 CAN protocol: command ids, frame layouts, unit conversions (no I/O).

Classic CAN, 1 Mbit/s, 11-bit ids. The arbitration id is ``(command << 2) | device_id`` (device id 2 bits,
default 0). Finger ``f`` (0 index, 1 middle, 2 ring, 3 thumb) carries joints ``4f .. 4f+3`` (base to tip)
as four little-endian int16 in one 8-byte frame, both for positions (``FINGER_POSE + f``) and for torque
commands (``SET_TORQUE + f``).

Units on the wire: positions in counts of ``333.3 / 65536`` degrees; torques as PWM duty counts
(``tau_cov_const`` = 1200 counts per N m on the 12 V V4 hand), clamped per joint to
:data:`hardware.allegro.MAX_PWM_COUNTS`. Facts: ``shared/reference/hardware_facts.md`` section 1.
"""

from __future__ import annotations

import enum
import math
import struct
from dataclasses import dataclass

import numpy as np

from .. import allegro
from ..errors import DeviceError

BITRATE = 1_000_000
"""Bus speed of the hand (bit/s); PCAN adapters default to 500 kbit/s, so always pass it."""


class Cmd(enum.IntEnum):
    """Command ids before the ``<< 2`` shift."""

    SYSTEM_ON = 0x40
    SYSTEM_OFF = 0x41
    SET_TORQUE = 0x60  # + finger; the stock driver notes the manual's 0x50 is wrong
    CONFIG = 0x68
    HAND_INFO = 0x80
    SET_PERIOD = 0x81
    SERIAL = 0x88
    FINGER_POSE = 0x20  # + finger
    IMU = 0x30
    TEMPERATURE = 0x38  # + finger
    SET_POSE = 0xE0  # + finger (unused by the stock driver)


class Status(enum.IntFlag):
    """Bits of the HAND_INFO status byte."""

    SERVO_ON = 0x01
    HIGH_TEMPERATURE = 0x02
    INTERNAL_COMM_FAULT = 0x04
    FAULT_8 = 0x08
    FAULT_16 = 0x10


FAULT_BITS = Status.HIGH_TEMPERATURE | Status.INTERNAL_COMM_FAULT | Status.FAULT_8 | Status.FAULT_16
"""Status bits that mean the hand must not be driven."""

RAD_PER_COUNT = 333.3 / 65536.0 * math.pi / 180.0
"""Joint position resolution (rad per int16 count)."""

PWM_PER_NM = 1200.0
"""``tau_cov_const`` of the V4 (12 V) hand: PWM counts per N m; also the global PWM cap."""

ALL_FINGERS_MASK = 0x0F


def arbitration_id(cmd: int, device_id: int = 0) -> int:
    """11-bit CAN id of ``cmd`` for hand ``device_id`` (0..3)."""
    if not 0 <= device_id <= 3:
        raise ValueError(f"Allegro device_id must be 0..3, got {device_id}")
    return (int(cmd) << 2) | device_id


def split_id(arbitration_id_: int) -> tuple[int, int]:
    """(command, device id) of a received frame's id."""
    return (arbitration_id_ & ~0x3) >> 2, arbitration_id_ & 0x3


def encode_positions(q_rad: np.ndarray) -> bytes:
    """Four joint angles (4,) rad -> 8 bytes (int16 LE counts); raises DeviceError if out of int16 range."""
    counts = np.round(np.asarray(q_rad, dtype=float) / RAD_PER_COUNT)
    if counts.shape != (4,) or np.any(np.abs(counts) > 32767):
        raise DeviceError(f"Allegro position frame needs 4 angles within +-{32767 * RAD_PER_COUNT:.2f} rad, "
                          f"got {np.asarray(q_rad).tolist()}")
    return struct.pack("<4h", *counts.astype(int))


def decode_positions(data: bytes | bytearray) -> np.ndarray:
    """8-byte FINGER_POSE payload -> (4,) rad; raises DeviceError on a wrong length."""
    if len(data) != 8:
        raise DeviceError(f"Allegro FINGER_POSE frame must carry 8 bytes (4 x int16), got {len(data)}")
    return np.array(struct.unpack("<4h", bytes(data)), dtype=float) * RAD_PER_COUNT


def clamp_pwm(pwm: np.ndarray, limits: np.ndarray = allegro.MAX_PWM_COUNTS) -> np.ndarray:
    """Clamp PWM counts (16,) or (4,) to the per-joint limits and the global cap of 1200."""
    lim = np.minimum(np.asarray(limits, dtype=float), PWM_PER_NM)
    return np.clip(np.asarray(pwm, dtype=float), -lim, lim)


def encode_torque(pwm4: np.ndarray) -> bytes:
    """Four PWM duty counts (4,) -> 8 bytes int16 LE (values clamped into int16)."""
    counts = np.clip(np.round(np.asarray(pwm4, dtype=float)), -32768, 32767).astype(int)
    if counts.shape != (4,):
        raise ValueError(f"a SET_TORQUE frame carries 4 joints, got shape {counts.shape}")
    return struct.pack("<4h", *counts)


def decode_torque(data: bytes | bytearray) -> np.ndarray:
    """8-byte SET_TORQUE payload -> (4,) PWM counts."""
    if len(data) != 8:
        raise DeviceError(f"Allegro SET_TORQUE frame must carry 8 bytes, got {len(data)}")
    return np.array(struct.unpack("<4h", bytes(data)), dtype=float)


def encode_period(position_ms: int, imu_ms: int = 0, temperature_ms: int = 0) -> bytes:
    """SET_PERIOD payload: int16 LE periods (ms) of the position, IMU and temperature streams (0 = off)."""
    return struct.pack("<3h", int(position_ms), int(imu_ms), int(temperature_ms))


def decode_period(data: bytes | bytearray) -> tuple[int, int, int]:
    """(position, imu, temperature) periods (ms) from a 6-byte (or longer, 4th value ignored) payload."""
    if len(data) < 6:
        raise DeviceError(f"Allegro SET_PERIOD frame must carry at least 6 bytes, got {len(data)}")
    return struct.unpack("<3h", bytes(data[:6]))


@dataclass(frozen=True)
class HandInfo:
    """HAND_INFO reply: versions, handedness, temperature (deg C) and the status byte."""

    hw_version: int
    fw_version: int
    hand_type: int  # 0 right, 1 left
    temperature_c: int
    status: Status

    @property
    def is_right(self) -> bool:
        return self.hand_type == 0

    @property
    def faults(self) -> Status:
        return Status(self.status & FAULT_BITS)

    def encode(self) -> bytes:
        return struct.pack("<HHBBB", self.hw_version, self.fw_version, self.hand_type,
                           max(0, min(255, self.temperature_c)), int(self.status))

    @classmethod
    def decode(cls, data: bytes | bytearray) -> HandInfo:
        if len(data) < 7:
            raise DeviceError(f"Allegro HAND_INFO reply must carry 7 bytes, got {len(data)}")
        hw, fw, kind, temp, status = struct.unpack("<HHBBB", bytes(data[:7]))
        return cls(hw, fw, kind, temp, Status(status))


def decode_temperatures(data: bytes | bytearray) -> np.ndarray:
    """TEMPERATURE reply (4 bytes, one per joint of the finger) -> (4,) deg C.

    The one-byte-per-joint layout is our reading of the stock driver and should be confirmed on the hand.
    """
    if len(data) < 4:
        raise DeviceError(f"Allegro TEMPERATURE reply must carry 4 bytes, got {len(data)}")
    return np.array(list(bytes(data[:4])), dtype=float)


def describe_faults(status: Status) -> str:
    names = {Status.HIGH_TEMPERATURE: "high temperature", Status.INTERNAL_COMM_FAULT: "internal communication fault",
             Status.FAULT_8: "fault bit 0x08", Status.FAULT_16: "fault bit 0x10"}
    return ", ".join(n for bit, n in names.items() if status & bit) or "none"

"""The Allegro V4 CAN driver against the firmware simulator on python-can's virtual bus."""

from __future__ import annotations

import threading
import time
import uuid

import numpy as np
import pytest

from hardware import allegro
from hardware.drivers import allegro_protocol as proto
from hardware.drivers.allegro_can import AllegroCanConfig, AllegroCanHand
from hardware.drivers.allegro_firmware_sim import AllegroFirmwareSim
from hardware.drivers.allegro_protocol import Cmd
from hardware.errors import DeviceError, SafetyError


def wait_until(pred, timeout_s: float = 1.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(0.005)
    return pred()


@pytest.fixture
def channel() -> str:
    return f"allegro-{uuid.uuid4().hex[:8]}"


@pytest.fixture
def sim(channel):
    s = AllegroFirmwareSim(channel).start()
    yield s
    s.stop()


@pytest.fixture
def hand(sim, channel):
    h = AllegroCanHand(AllegroCanConfig(interface="virtual", channel=channel))
    h.connect()
    yield h
    h.close()
    assert not any(t.name.startswith("allegro-") and t.is_alive() for t in threading.enumerate()
                   if t.name != "allegro-firmware-sim")


def test_wire_ids_match_the_candump_trace():
    assert proto.arbitration_id(Cmd.FINGER_POSE) == 0x080
    assert proto.arbitration_id(Cmd.FINGER_POSE + 3) == 0x08C
    assert proto.arbitration_id(Cmd.SET_TORQUE) == 0x180
    assert proto.arbitration_id(Cmd.HAND_INFO) == 0x200
    assert proto.arbitration_id(Cmd.TEMPERATURE + 3) == 0x0EC
    assert proto.split_id(proto.arbitration_id(Cmd.SET_TORQUE + 2, 1)) == (Cmd.SET_TORQUE + 2, 1)


def test_position_and_torque_encoding_round_trip():
    q = np.array([0.1, -0.2, 1.5, -0.05])
    back = proto.decode_positions(proto.encode_positions(q))
    assert np.allclose(back, q, atol=proto.RAD_PER_COUNT / 2 + 1e-12)
    # 333.3 / 65536 degrees per count: 1000 counts is 5.0858 degrees
    assert proto.decode_positions((1000).to_bytes(2, "little") + bytes(6))[0] == pytest.approx(np.radians(5.0858), 1e-4)
    assert np.array_equal(proto.decode_torque(proto.encode_torque([100, -200, 3, 40000])), [100, -200, 3, 32767])
    assert np.array_equal(proto.clamp_pwm(np.full(16, 5000.0)), allegro.MAX_PWM_COUNTS)
    with pytest.raises(DeviceError, match="8 bytes"):
        proto.decode_positions(bytes(6))
    info = proto.HandInfo(4, 258, 0, 40, proto.Status.SERVO_ON | proto.Status.HIGH_TEMPERATURE)
    assert proto.HandInfo.decode(info.encode()) == info
    assert info.faults == proto.Status.HIGH_TEMPERATURE


def test_init_sequence_and_streaming(hand, sim):
    assert sim.received[:5] == [Cmd.SYSTEM_OFF, Cmd.HAND_INFO, Cmd.SERIAL, Cmd.SET_PERIOD, Cmd.SYSTEM_ON]
    assert sim.period_ms == 3 and sim.servo_on
    assert hand.serial == "SAH040S1" and hand.info.hw_version == 4
    start = hand.stats.cycles
    time.sleep(0.3)
    # streaming at one set per 3 ms: ~100 sets in 0.3 s (loose: the test machine is shared)
    assert hand.stats.cycles - start > 30
    assert hand.stats.torque_frames_sent >= 4 * (hand.stats.cycles - start) - 8
    state = hand.read_state()
    assert np.allclose(state.positions_rad, sim.positions_rad, atol=0.01)


def test_torque_produces_motion_to_the_target(hand, sim):
    target = allegro.HOME_POSE_RAD.copy()
    target[[1, 6, 13]] += [0.5, -0.4, 0.3]
    applied = hand.command_positions(target)
    assert np.array_equal(applied, np.clip(target, allegro.JOINT_LOWER_RAD, allegro.JOINT_UPPER_RAD))
    peak = np.zeros(16)
    deadline = time.monotonic() + 0.8
    while time.monotonic() < deadline:
        peak = np.maximum(peak, np.abs(hand.read_state().efforts) * proto.PWM_PER_NM)
        time.sleep(0.01)
    state = hand.read_state()
    assert np.max(np.abs(state.positions_rad - applied)) < 0.02
    assert np.all(peak <= allegro.MAX_PWM_COUNTS + 1e-9) and peak[1] > 100  # saturating, within limits
    assert np.all(np.abs(sim.pwm) <= allegro.MAX_PWM_COUNTS)


def test_targets_are_clipped_and_bad_commands_refused(hand):
    applied = hand.command_positions(np.full(16, 5.0))
    assert np.array_equal(applied, allegro.JOINT_UPPER_RAD)
    with pytest.raises(SafetyError, match="expected 16"):
        hand.command_positions(np.zeros(15))
    with pytest.raises(SafetyError, match="non-finite"):
        hand.command_positions(np.full(16, np.nan))


def test_silent_bus_at_connect_is_a_clear_error(channel):
    h = AllegroCanHand(AllegroCanConfig(interface="virtual", channel=channel, init_timeout_s=0.1))
    with pytest.raises(DeviceError, match="no HAND_INFO reply.*silent bus.*1000000 bit/s"):
        h.connect()
    assert not h.is_connected


def test_silent_bus_while_running_zeroes_torque_and_stops(hand, sim):
    sim.silent = True
    assert wait_until(lambda: hand.fault != "", 0.5)
    assert "silent bus" in hand.fault and hand.stopped
    assert wait_until(lambda: not np.any(sim.pwm), 0.2)
    with pytest.raises(SafetyError, match="fault"):
        hand.command_positions(allegro.HOME_POSE_RAD)
    with pytest.raises(SafetyError, match="old"):
        hand.read_state()
    sim.silent = False  # the bus comes back: clear_stop re-arms
    time.sleep(0.05)
    hand.clear_stop()
    time.sleep(0.1)
    assert hand.fault == "" and not hand.stopped
    hand.command_positions(allegro.HOME_POSE_RAD)


@pytest.mark.parametrize("bits, temperature, expect", [
    (proto.Status.INTERNAL_COMM_FAULT, 35, "internal communication fault"),
    (0, 80, "temperature 80 C exceeds 65"),
])
def test_status_and_temperature_faults(hand, sim, bits, temperature, expect):
    sim.status_bits, sim.temperature_c = int(bits), temperature
    assert wait_until(lambda: hand.fault != "", 1.0)
    assert expect in hand.fault and hand.stopped
    assert wait_until(lambda: not np.any(sim.pwm), 0.2)


def test_dropped_frames_are_counted_and_tolerated(hand, sim):
    sim.drop_prob = 0.1
    time.sleep(0.4)
    assert hand.stats.dropped_cycles > 0 and hand.fault == ""
    sim.drop_finger = 3  # the thumb never arrives: no complete joint state -> watchdog
    assert wait_until(lambda: hand.fault != "", 0.5)
    assert "dropped frames" in hand.fault


def test_out_of_range_reading_faults_naming_the_joint(hand, sim):
    sim.corrupt_joint = 5
    assert wait_until(lambda: hand.fault != "", 0.5)
    assert "mf_j1" in hand.fault and "out of range" in hand.fault


def test_malformed_frames_are_counted(hand, sim):
    sim.short_frames = True
    assert wait_until(lambda: hand.fault != "", 0.5)
    assert hand.stats.bad_frames > 0


def test_zero_offsets_and_directions(sim, channel):
    offsets = np.zeros(16)
    offsets[2] = 0.1
    dirs = np.ones(16, int)
    dirs[0] = -1
    cfg = AllegroCanConfig(interface="virtual", channel=channel, zero_offsets_rad=tuple(offsets),
                           joint_directions=tuple(int(d) for d in dirs))
    with AllegroCanHand(cfg) as h:
        q = h.read_state().positions_rad
        raw = sim.positions_rad
        assert q[2] == pytest.approx(raw[2] - 0.1, abs=1e-3)
        assert q[0] == pytest.approx(-raw[0], abs=1e-3)


def test_close_shuts_the_hand_down(sim, channel):
    h = AllegroCanHand(AllegroCanConfig(interface="virtual", channel=channel))
    h.connect()
    h.command_positions(allegro.HOME_POSE_RAD + 0.2)
    time.sleep(0.05)
    h.close()
    assert wait_until(lambda: not sim.servo_on, 0.5)
    assert sim.period_ms == 0 and not np.any(sim.pwm)
    assert not any(t.name == "allegro-allegro" and t.is_alive() for t in threading.enumerate())
    h.close()  # idempotent

"""Checks on the real robot (marked ``hardware``: skipped unless DEXMOVE_HARDWARE_CONFIG names a config).

They only read and hold: no command moves the arm or the hand away from where they are.
"""

from __future__ import annotations

import os
import time

import numpy as np
import pytest

pytestmark = pytest.mark.hardware


@pytest.fixture(scope="module")
def cfg():
    from hardware.drivers.config import load_hardware_config

    return load_hardware_config(os.environ["DEXMOVE_HARDWARE_CONFIG"])


def test_every_device_connects_and_reads(cfg):
    from hardware.drivers.check import check_hardware

    failed = [f"{r.name}: {r.detail}" for r in check_hardware(cfg, connect=True) if not r.ok]
    assert not failed, failed


def test_hand_streams_at_the_hand_rate_and_holds(cfg):
    from hardware.drivers.build import _hand

    with _hand(cfg) as hand:
        c0 = hand.stats.cycles
        time.sleep(1.0)
        rate = hand.stats.cycles - c0
        assert rate > 0.9 * 1000 / cfg.hand.period_ms, rate
        assert hand.fault == "" and hand.info.hw_version == 4
        q = hand.read_state().positions_rad
        hand.command_positions(q)  # hold where it is
        time.sleep(0.3)
        assert np.max(np.abs(hand.read_state().positions_rad - q)) < 0.05


def test_rig_state_is_fresh_and_the_estop_stops(cfg):
    from hardware.drivers.build import build_hardware_rig

    with build_hardware_rig(cfg) as rig:
        now = rig.clock.now()
        assert now - rig.arm.read_state().stamp_s < 0.1
        assert now - rig.hand.read_state().stamp_s < 0.1
        rig.monitor.emergency_stop("hardware test")
        assert rig.arm.stopped and rig.hand.stopped
        from hardware.errors import SafetyError

        with pytest.raises(SafetyError):
            rig.hand.command_positions(rig.hand.read_state().positions_rad)

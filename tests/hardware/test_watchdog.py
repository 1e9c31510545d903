"""The stale-data watchdog: a stamp that is not finite, or newer than the clock by more than 50 ms, is stale -
for every sensor of the simulator and for every source the safety monitor watches (and it stops the rig)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from hardware.errors import StaleSensorError
from hardware.interfaces.base import FUTURE_STAMP_TOLERANCE_S, stamp_problem
from hardware.safety import SafetyConfig, WatchedTactile, WatchedTracker, make_safe_rig
from hardware.scene import load_scene_text
from hardware.sim import build_sim

SCENE = """
name: watchdog
table: {size: [1.0, 0.8], friction: 0.5}
objects:
  - {name: book, shape: box, size: [0.21, 0.15, 0.03], mass: 0.5, pose: [0.1, -0.15, 0]}
"""
BAD_STAMPS = {"nan": lambda now: math.nan, "+inf": lambda now: math.inf, "-inf": lambda now: -math.inf,
              "1 s ahead": lambda now: now + 1.0, "60 ms ahead": lambda now: now + 0.06,
              "not a number": lambda now: "soon", "None": lambda now: None}
GOOD_STAMPS = {"now": lambda now: now, "40 ms ahead": lambda now: now + 0.04, "50 ms old": lambda now: now - 0.05}


@pytest.fixture(scope="module")
def scene():
    return load_scene_text(SCENE, source="watchdog.yaml")


def test_the_rule():
    assert FUTURE_STAMP_TOLERANCE_S == 0.05
    assert stamp_problem(1.0, 1.0, 0.1) is None and stamp_problem(1.04, 1.0, 0.1) is None
    assert "ms old" in stamp_problem(0.8, 1.0, 0.1)
    assert "in the future" in stamp_problem(1.06, 1.0, 0.1)
    assert "no valid time stamp" in stamp_problem(math.nan, 1.0, 0.1)
    assert "no valid time stamp" in stamp_problem(math.inf, 1.0, 0.1)
    assert "no usable time stamp" in stamp_problem(None, 1.0, 0.1)
    assert "the clock reads nan" in stamp_problem(1.0, math.nan, 0.1)


def _sim_sensors(scene):
    """Every simulated sensor (tactile, tracker, the three cameras), built but not rendering."""
    world, rig = build_sim(scene, cameras=True)
    return world, {"tactile": rig.tactile, "tracker": rig.tracker, **rig.cameras}


@pytest.mark.parametrize("stamp", list(BAD_STAMPS))
def test_every_sim_sensor_calls_a_bad_stamp_stale(scene, stamp):
    world, sensors = _sim_sensors(scene)
    world.advance(0.2)
    assert set(sensors) == {"tactile", "tracker", "elbow", "left", "right"}
    for sensor in sensors.values():
        frame = SimpleNamespace(stamp_s=BAD_STAMPS[stamp](world.time))
        with pytest.raises(StaleSensorError, match=sensor.name):
            sensor._deliver(lambda f=frame: f)  # the path every sim read goes through
        sensor._last_frame = frame  # a stalled sensor keeps repeating it: still stale
        sensor.stall(1.0)
        with pytest.raises(StaleSensorError):
            sensor._deliver(lambda: SimpleNamespace(stamp_s=world.time))


@pytest.mark.parametrize("stamp", list(GOOD_STAMPS))
def test_every_sim_sensor_accepts_a_good_stamp(scene, stamp):
    world, sensors = _sim_sensors(scene)
    world.advance(0.2)
    for sensor in sensors.values():
        frame = SimpleNamespace(stamp_s=GOOD_STAMPS[stamp](world.time))
        assert sensor._deliver(lambda f=frame: f) is frame


def test_real_tactile_read_with_a_future_clock_is_stale(scene):
    world, rig = build_sim(scene, cameras=False)
    with rig:
        rig.tactile.read()
        with pytest.raises(StaleSensorError, match="in the future"):
            rig.tactile.check_fresh(world.time + 0.5, world.time)


def _safe(scene):
    world, rig = build_sim(scene, cameras=False)
    safe = make_safe_rig(rig, SafetyConfig())
    safe.connect()
    return world, safe, safe.monitor


@pytest.mark.parametrize("stamp", list(BAD_STAMPS))
def test_the_monitor_stops_the_rig_on_a_bad_stamp_of_any_source(scene, stamp):
    for source in ("sim_arm", "sim_hand", "sim_tactile", "sim_tracker"):
        world, safe, mon = _safe(scene)
        assert set(mon.sources) == {"sim_arm", "sim_hand", "sim_tactile", "sim_tracker"}
        assert mon.poll() and not safe.arm.stopped
        mon.sources[source] = lambda w=world: BAD_STAMPS[stamp](w.time)
        assert not mon.poll()
        assert safe.arm.stopped and safe.hand.stopped
        (event,) = mon.log("stale")
        assert event.device == source and "holding and stopped" in event.message
        safe.close()


@pytest.mark.parametrize("stamp", list(GOOD_STAMPS))
def test_the_monitor_keeps_running_on_a_good_stamp(scene, stamp):
    world, safe, mon = _safe(scene)
    world.advance(0.2)
    for source in list(mon.sources):
        mon.sources[source] = lambda: GOOD_STAMPS[stamp](world.time)
    assert mon.poll() and not safe.arm.stopped
    safe.close()


@pytest.mark.parametrize("watched", [WatchedTactile, WatchedTracker])
@pytest.mark.parametrize("stamp", ["nan", "1 s ahead", "60 ms ahead"])
def test_passively_watched_sensors_with_a_bad_stamp_stop_the_moving_rig(scene, watched, stamp):
    world, safe, mon = _safe(scene)
    inner = safe.tactile if watched is WatchedTactile else safe.tracker
    w = watched(inner, safe.clock)
    mon.passive = {w.name: w}
    p = safe.arm.read_state().wrist_pose
    safe.arm.command_wrist_pose(p)  # moving: passive sensors read now must be fresh
    w._record(BAD_STAMPS[stamp](world.time), world.time)
    assert not mon.poll() and safe.arm.stopped
    assert "while moving" in mon.log("stale")[0].message and w.name in mon.log("stale")[0].message
    safe.close()


def test_a_nan_stamp_in_a_real_read_holds_the_arm(scene):
    """End to end: the tracker starts stamping NaN; the clock's next poll stops arm and hand, which hold."""
    world, safe, mon = _safe(scene)
    tracker = safe.tracker
    original = tracker._measure
    tracker._measure = lambda: SimpleNamespace(**{**original().__dict__, "stamp_s": math.nan})
    safe.clock.sleep(0.02)  # the monitor's default source reads the tracker as the controller would
    assert safe.arm.stopped and "no valid time stamp" in mon.log("stale")[0].message
    held = world.commanded_wrist_pose().position.copy()
    world.advance(0.1)
    assert np.linalg.norm(world.commanded_wrist_pose().position - held) < 1e-9
    safe.close()

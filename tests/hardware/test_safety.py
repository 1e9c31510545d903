"""The safety layer in simulation: limits clamped or refused and reported, the watchdog, the e-stop."""

from __future__ import annotations

import time

import numpy as np
import pytest

from hardware import allegro
from hardware.errors import SafetyError
from hardware.geometry import Pose3D, axis_angle_to_quat, quat_mul
from hardware.safety import SafetyConfig, clear_estop, make_safe_rig, read_estop, trigger_estop
from hardware.scene import load_scene_text
from hardware.sim import build_sim

SCENE = """
name: safety
table: {size: [1.0, 0.8], friction: 0.5}
objects:
  - {name: book, shape: box, size: [0.21, 0.15, 0.03], mass: 0.5, pose: [0.1, -0.15, 0]}
"""
DOWN = np.array([0.0, 1.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def scene():
    return load_scene_text(SCENE, source="safety.yaml")


def safe_rig(scene, **cfg):
    world, rig = build_sim(scene, cameras=False)
    safe = make_safe_rig(rig, SafetyConfig(**cfg))
    safe.connect()
    return world, safe, safe.monitor


def test_workspace_clamped_and_reported(scene):
    world, rig, mon = safe_rig(scene)
    start = rig.arm.read_state().wrist_pose.position
    applied = rig.arm.command_wrist_pose(Pose3D(start + [0.0, 0.0, 5.0], DOWN))
    assert applied.position[2] <= rig.arm.workspace.upper_m[2] + 1e-9
    kinds = [e.kind for e in mon.events]
    assert kinds.count("clamped") == 2  # outside the box, and too far for one step
    assert "outside the workspace (z=" in mon.events[0].message
    # the step is limited to max speed x one command period
    assert np.linalg.norm(applied.position - start) == pytest.approx(0.25 / 30, rel=1e-6)
    rig.close()


def test_rotation_steps_are_clamped_to_the_angular_speed(scene):
    world, rig, mon = safe_rig(scene)
    start = rig.arm.read_state().wrist_pose
    turned = Pose3D(start.position, quat_mul(axis_angle_to_quat([0.0, 0.0, 1.0]), start.quat))
    applied = rig.arm.command_wrist_pose(turned)
    assert applied.rotation_angle_to(start) == pytest.approx(1.5 / 30, rel=1e-3)
    assert "deg" in mon.log("clamped")[0].message
    rig.close()


def test_refuse_mode_rejects_and_nothing_moves(scene):
    world, rig, mon = safe_rig(scene, mode="refuse")
    before = world.wrist_target
    with pytest.raises(SafetyError, match="outside the workspace.*refused"):
        rig.arm.command_wrist_pose(Pose3D([2.0, 0.0, 0.3], DOWN))
    with pytest.raises(SafetyError, match="wrist step"):
        rig.arm.command_wrist_pose(Pose3D(before.position + [0.1, 0, 0], DOWN))
    assert world.wrist_target == before
    q = rig.hand.read_state().positions_rad
    bad = q.copy()
    bad[3] = 3.0
    with pytest.raises(SafetyError, match="ff_j3=3.00"):
        rig.hand.command_positions(bad)
    with pytest.raises(SafetyError, match="not finite"):
        rig.arm.command_wrist_pose(Pose3D([np.nan, 0, 0.3], DOWN))
    assert [e.kind for e in mon.events] == ["refused"] * 4
    rig.close()


def test_joint_limits_and_speed_clamped(scene):
    world, rig, mon = safe_rig(scene)
    q0 = rig.hand.read_state().positions_rad
    applied = rig.hand.command_positions(q0 + 1.0)
    step = allegro.MAX_JOINT_SPEED_RAD_S / 30
    assert np.all(applied <= allegro.JOINT_UPPER_RAD + 1e-12)
    assert np.all(np.abs(applied - q0) <= step + 1e-9)
    assert {e.kind for e in mon.events} == {"clamped"}
    rig.clock.sleep(1 / 30)
    applied2 = rig.hand.command_positions(applied)  # within limits and speed: untouched
    assert np.array_equal(applied2, applied) and len(mon.events) == 2
    rig.close()


def test_streamed_targets_move_at_the_speed_limit(scene):
    world, rig, mon = safe_rig(scene)
    p = rig.arm.read_state().wrist_pose.position.copy()
    goal = p + [0.30, 0.0, 0.0]
    for _ in range(15):  # 0.5 s at 30 Hz
        rig.arm.command_wrist_pose(Pose3D(goal, DOWN))
        rig.clock.sleep(1 / 30)
    moved = world.wrist_target.position[0] - p[0]
    assert moved == pytest.approx(0.25 * 0.5, abs=0.01)
    rig.close()


def test_watchdog_stops_motion_within_100_ms_of_stale_data(scene):
    world, rig, mon = safe_rig(scene)
    p = rig.arm.read_state().wrist_pose.position.copy()
    rig.tactile.read()
    t_stall = world.time
    rig.tactile.stall(1.0)
    stopped_at = None
    for k in range(30):
        try:
            rig.arm.command_wrist_pose(Pose3D(p + [0.004 * (k + 1), 0.0, 0.0], DOWN))
        except SafetyError:
            stopped_at = stopped_at or world.time
        rig.clock.sleep(1 / 30)
    stale = mon.log("stale")
    assert len(stale) == 1 and "sim_tactile" in stale[0].message
    # data became older than 100 ms at t_stall + 0.1; the stop came within one poll after that
    assert t_stall + 0.1 <= stale[0].stamp_s <= t_stall + 0.1 + 0.02
    assert rig.arm.stopped and rig.hand.stopped
    held = world.commanded_wrist_pose().position.copy()
    rig.clock.sleep(0.1)
    assert np.linalg.norm(world.commanded_wrist_pose().position - held) < 1e-9
    assert np.linalg.norm(world.wrist_velocity()[0]) < 0.01
    assert stopped_at is not None
    rig.close()


def test_estop_file_and_in_process_estop(scene, tmp_path):
    latch = tmp_path / "estop.json"
    world, rig, mon = safe_rig(scene, estop_file=latch)
    rig.clock.sleep(0.05)
    assert not rig.arm.stopped
    trigger_estop(latch, "operator pressed stop")
    assert read_estop(latch)["reason"] == "operator pressed stop"
    rig.clock.sleep(0.02)
    assert rig.arm.stopped and rig.hand.stopped and mon.log("estop")
    with pytest.raises(SafetyError, match="emergency stop"):
        rig.hand.command_positions(allegro.HOME_POSE_RAD)
    assert clear_estop(latch) and not clear_estop(latch)
    rig.clear_stop()
    rig.clock.sleep(0.02)
    assert not rig.arm.stopped
    mon.emergency_stop("TUI stop button")
    assert rig.arm.stopped and mon.log("estop")[-1].message == "TUI stop button"
    rig.close()


def test_realtime_rig_runs_the_monitor_thread_while_connected(scene):
    world, rig = build_sim(scene, cameras=False)
    safe = make_safe_rig(rig, SafetyConfig(), realtime=True)
    with safe:
        assert safe.monitor._thread.is_alive()
        safe.monitor.emergency_stop("x")  # the thread itself must not die or spin
        time.sleep(0.05)
        assert safe.monitor._thread.is_alive() and safe.arm.stopped
    assert safe.monitor._thread is None


def test_passive_watch_stops_only_while_commanding(scene):
    world, rig = build_sim(scene, cameras=False)
    safe = make_safe_rig(rig, SafetyConfig(), realtime=True)
    safe.realtime = False  # poll by hand (simulated time), no thread
    safe.connect()
    mon = safe.monitor
    assert set(mon.passive) == {"sim_tactile", "sim_tracker"} and set(mon.sources) == {"sim_arm", "sim_hand"}
    safe.tactile.read()
    world.advance(0.3)  # idle: old tactile data does not matter
    assert mon.poll() and not safe.arm.stopped
    p = safe.arm.read_state().wrist_pose
    safe.arm.command_wrist_pose(p)
    safe.tactile.read()  # read during the motion: fresh
    assert mon.poll()
    world.advance(0.06)
    safe.arm.command_wrist_pose(p)
    world.advance(0.06)  # tactile now 120 ms old while the arm is commanded
    assert not mon.poll() and safe.arm.stopped and "sim_tactile" in mon.log("stale")[0].message
    safe.close()


def test_safe_rig_keeps_the_scene():
    from hardware.safety import make_safe_rig
    from hardware.sim import SimRigSettings, build_sim_rig

    _, rig = build_sim_rig(SimRigSettings(perception="model"))
    safe = make_safe_rig(rig)
    assert safe.scene is rig.scene and safe.scene is not None

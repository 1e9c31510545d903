"""Contract tests over every simulated device, through the abstract interfaces only."""

import numpy as np
import pytest

from hardware import allegro
from hardware.errors import NotConnectedError, SafetyError, StaleSensorError
from hardware.geometry import Pose3D
from hardware.interfaces import Arm, DepthCamera, Hand, ObjectTracker, TactileSensor
from hardware.sim import SimSensorsConfig, TrackerNoiseConfig, build_sim
from hardware.tactile_layout import NUM_MARKERS


@pytest.fixture
def rig(small_scene):
    world, rig = build_sim(small_scene, cameras=False)
    with rig:
        yield world, rig


def test_every_device_needs_connect(small_scene):
    _, rig = build_sim(small_scene, cameras=False)
    calls = [rig.arm.read_state, rig.hand.read_state, rig.tactile.read, rig.tracker.read,
             lambda: rig.arm.command_wrist_pose(Pose3D.identity()),
             lambda: rig.hand.command_positions(np.zeros(16))]
    for call in calls:
        with pytest.raises(NotConnectedError, match="connect"):
            call()
    # schema is readable while disconnected
    assert rig.hand.num_joints == 16 and rig.hand.lower_rad.shape == (16,)
    assert set(rig.tracker.object_names) == {"book", "can"}
    with rig:
        assert all(d.is_connected for d in rig.devices)
    assert not any(d.is_connected for d in rig.devices)
    rig.close()  # idempotent


def test_roles_implement_the_interfaces(rig):
    _, r = rig
    assert isinstance(r.arm, Arm) and isinstance(r.hand, Hand)
    assert isinstance(r.tactile, TactileSensor) and isinstance(r.tracker, ObjectTracker)


def test_observations_schema_and_finite(rig):
    world, r = rig
    r.clock.sleep(0.1)
    arm = r.arm.read_state()
    hand = r.hand.read_state()
    tac = r.tactile.read()
    trk = r.tracker.read()
    for stamp in (arm.stamp_s, hand.stamp_s, tac.stamp_s, trk.stamp_s):
        assert stamp == pytest.approx(world.time)
    assert np.all(np.isfinite(arm.wrist_pose.as_array()))
    assert hand.positions_rad.shape == (16,) and np.all(np.isfinite(hand.positions_rad))
    assert hand.joint_positions_m.shape == (16, 3)
    assert tac.field.shape == (4, NUM_MARKERS, 4) and tac.depth_m.shape == (4,)
    assert np.all(tac.field >= -1) and np.all(tac.field <= 1)
    assert set(trk.objects) == {"book", "can"} and not trk["book"].lost
    assert trk["book"].pose2d.distance_to(world.scene.object("book").pose2d) < 1e-3


def test_arm_moves_within_speed_limit_and_rejects_outside_workspace(rig):
    world, r = rig
    start = r.arm.read_state().wrist_pose
    target = Pose3D(start.position + [0.05, 0.02, -0.03], start.quat)
    applied = r.arm.command_wrist_pose(target)
    assert applied == target
    r.clock.sleep(1.0)
    state = r.arm.read_state()
    assert np.linalg.norm(state.wrist_pose.position - target.position) < 3e-3
    assert not state.moving
    before = world.commanded_wrist_pose()
    for bad in ([5.0, 0.0, 0.3], [0.0, 0.0, -0.2], [np.nan, 0.0, 0.3]):
        with pytest.raises(SafetyError, match="rejected"):
            r.arm.command_wrist_pose(Pose3D(np.array(bad), start.quat))
    r.clock.sleep(0.2)
    assert np.allclose(world.commanded_wrist_pose().position, before.position)
    assert r.arm.read_state().target_pose == target


def test_stop_latches_and_holds(rig):
    world, r = rig
    start = r.arm.read_state().wrist_pose
    r.arm.command_wrist_pose(Pose3D(start.position + [0.2, 0, 0], start.quat))
    r.hand.command_positions(r.hand.upper_rad)
    r.clock.sleep(0.2)
    r.stop("test")
    held_wrist = world.commanded_wrist_pose().position.copy()
    held_hand = r.hand.read_state().targets_rad.copy()
    r.clock.sleep(0.5)
    assert np.allclose(world.commanded_wrist_pose().position, held_wrist)
    assert np.allclose(r.hand.read_state().targets_rad, held_hand)
    with pytest.raises(SafetyError, match="stopped"):
        r.arm.command_wrist_pose(start)
    with pytest.raises(SafetyError, match="stopped"):
        r.hand.command_positions(r.hand.lower_rad)
    r.clear_stop()
    r.arm.command_wrist_pose(start)


def test_hand_clips_and_rejects(rig):
    world, r = rig
    lo, hi = r.hand.lower_rad, r.hand.upper_rad
    applied = r.hand.command_positions(hi + 1.0)
    assert np.allclose(applied, hi)
    # a reachable, collision-free posture is tracked by the joint PD loop
    target = allegro.clip_to_limits(allegro.HOME_POSE_RAD + 0.15)
    r.hand.command_positions(target)
    r.clock.sleep(1.0)
    assert np.abs(r.hand.read_state().positions_rad - target).max() < 0.05
    r.hand.command_positions(hi)
    r.clock.sleep(0.5)
    before = r.hand.read_state().targets_rad
    for bad in (np.zeros(15), np.full(16, np.nan)):
        with pytest.raises(SafetyError, match="rejected"):
            r.hand.command_positions(bad)
    assert np.allclose(r.hand.read_state().targets_rad, before)
    mid = 0.5 * (lo + hi)
    r.hand.command_positions(mid)
    r.clock.sleep(1.0 / 30)
    # the setpoint moves at no more than the joint speed limit
    assert np.all(np.abs(world.data.ctrl[world.hand_actuator_ids] - hi) <= r.hand.max_speed_rad_s / 30 + 1e-6)


def _frames_over_time(r, n: int) -> list:
    """``n`` tracker frames, one per control step (reads at one instant give one frame)."""
    out = []
    for _ in range(n):
        out.append(r.tracker.read())
        r.clock.sleep(1.0 / 30)
    return out


def test_tracker_noise_dropout_and_lost_flag(small_scene):
    sensors = SimSensorsConfig(tracker=TrackerNoiseConfig(position_noise_m=0.01, dropout_prob=0.5))
    world, r = build_sim(small_scene, sensors=sensors, seed=4, cameras=False)
    with r:
        frames = _frames_over_time(r, 40)
        assert r.tracker.read() is r.tracker.read()  # one measurement per instant
    lost = [f["book"].lost for f in frames]
    assert any(lost) and not all(lost)
    seen = [f["book"] for f in frames if not f["book"].lost]
    errs = [s.pose2d.distance_to(world.scene.object("book").pose2d) for s in seen]
    assert 0.001 < np.mean(errs) < 0.03
    for f in frames:
        if f["book"].lost and not np.isnan(f["book"].last_seen_s):
            assert f["book"].last_seen_s <= f.stamp_s
    # same seed, same readings
    _, r2 = build_sim(small_scene, sensors=sensors, seed=4, cameras=False)
    with r2:
        frames2 = _frames_over_time(r2, 40)
    assert [f["book"].lost for f in frames2] == lost


def test_stale_watchdog_message(rig):
    _, r = rig
    with pytest.raises(StaleSensorError, match="ms old"):
        r.tactile.check_fresh(0.0, 1.0)


def test_unknown_object_lists_known(rig):
    _, r = rig
    with pytest.raises(KeyError, match="book"):
        r.tracker.read()["nope"]


def test_clock_steps_physics(rig):
    world, r = rig
    t0 = r.clock.now()
    r.clock.sleep_until(t0 + 0.5)
    assert r.clock.now() == pytest.approx(t0 + 0.5, abs=world.timestep_s)


@pytest.mark.render
def test_cameras_implement_interface(small_scene):
    _, r = build_sim(small_scene)
    assert set(r.cameras) == {"elbow", "left", "right"}
    with r:
        for cam in r.cameras.values():
            assert isinstance(cam, DepthCamera) and cam.has_segmentation
            f = cam.capture()
            k = cam.intrinsics
            assert f.color.shape == (k.height, k.width, 3) and f.color.dtype == np.uint8
            assert f.depth_m.shape == (k.height, k.width) and np.all(np.isfinite(f.depth_m))
            assert f.segmentation.shape == (k.height, k.width)


def test_stalled_sensor_trips_the_watchdog_then_recovers(rig):
    world, r = rig
    r.tactile.read()
    r.tracker.read()
    r.tactile.stall(0.5)
    r.tracker.stall(0.5)
    r.clock.sleep(0.05)
    r.tactile.read()  # 50 ms old: within the 100 ms watchdog
    r.clock.sleep(0.2)
    with pytest.raises(StaleSensorError, match="sim_tactile"):
        r.tactile.read()
    with pytest.raises(StaleSensorError, match="sim_tracker"):
        r.tracker.read()
    r.clock.sleep(0.4)
    assert r.tactile.read().stamp_s == pytest.approx(world.time)
    assert r.tracker.read().stamp_s == pytest.approx(world.time)


def test_broken_render_backend_gives_a_hint():
    """A camera on a backend that cannot render says how to fix it (run apart: MUJOCO_GL is per process)."""
    import os
    import subprocess
    import sys

    code = ("from hardware.scene import load_default_scene\n"
            "from hardware.sim import build_sim\n"
            "from hardware.errors import DeviceError\n"
            "w, rig = build_sim(load_default_scene())\n"
            "try:\n    rig.connect()\nexcept DeviceError as e:\n    print('HINT', e)\n")
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["MUJOCO_GL"] = "glfw"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert "HINT camera 'elbow'" in out.stdout, out.stdout + out.stderr
    assert "MUJOCO_GL=egl" in out.stdout


@pytest.mark.render
def test_stalled_camera_stalls_colour_too(small_scene):
    world, r = build_sim(small_scene)
    with r:
        cam = r.cameras["elbow"]
        cam.capture()
        cam.stall(1.0)
        r.clock.sleep(0.3)
        with pytest.raises(StaleSensorError, match="elbow"):
            cam.capture()
        with pytest.raises(StaleSensorError, match="elbow"):
            cam.capture_color()
        r.clock.sleep(1.0)
        assert cam.capture_color().shape == (cam.intrinsics.height, cam.intrinsics.width, 3)

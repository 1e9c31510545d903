"""The Franka FR3 driver against the franky stand-in (module object injected)."""

from __future__ import annotations

import sys
import time

import numpy as np
import pytest

from hardware.arm_reach import ArmReachConfig
from hardware.drivers.franka import FrankaArm, FrankaConfig, from_xyzw, to_xyzw
from hardware.drivers.standins.franky import make_franky
from hardware.errors import ConfigError, DeviceError, SafetyError
from hardware.geometry import Pose3D, axis_angle_to_quat
from hardware.optional import MissingDependencyError

BASE = Pose3D(np.array([-0.55, 0.0, 0.0]), axis_angle_to_quat([0.0, 0.0, 0.1]))
FLANGE = Pose3D(np.array([0.0, 0.0, 0.03]), axis_angle_to_quat([0.0, 0.0, np.pi / 4]))
DOWN = np.array([0.0, 1.0, 0.0, 0.0])


@pytest.fixture
def arm():
    a = FrankaArm(FrankaConfig(address="10.0.0.2", base_in_table=BASE, wrist_in_flange=FLANGE,
                               relative_dynamics_factor=0.2), module=make_franky())
    a.connect()
    yield a
    a.close()


def test_missing_franky_gives_the_install_hint(monkeypatch):
    monkeypatch.setitem(sys.modules, "franky", None)  # import franky raises ImportError
    with pytest.raises(MissingDependencyError, match=r"pip install 'dexmove\[hardware\]'"):
        FrankaArm().connect()


def test_quaternion_order_conversions():
    q = np.array([0.9, 0.1, 0.2, 0.3])
    assert np.array_equal(to_xyzw(q), [0.1, 0.2, 0.3, 0.9]) and np.array_equal(from_xyzw(to_xyzw(q)), q)


def test_connect_sets_dynamics_factor_and_recovers(arm):
    assert arm.robot.relative_dynamics_factor == 0.2 and arm.robot.recoveries == 1
    arm.set_dynamics_factor(0.5)
    assert arm.dynamics_factor == 0.5
    with pytest.raises(ConfigError, match=r"\(0, 1\]"):
        arm.set_dynamics_factor(1.5)
    with pytest.raises(ConfigError):
        FrankaConfig(relative_dynamics_factor=0.0)


def test_unreachable_robot_is_a_device_error():
    with pytest.raises(DeviceError, match="cannot connect to the robot at unreachable.*FCI"):
        FrankaArm(FrankaConfig(address="unreachable"), module=make_franky()).connect()


def test_targets_are_sent_as_absolute_async_motions_in_the_base_frame(arm):
    target = Pose3D(np.array([-0.1, 0.05, 0.3]), DOWN)
    arm.command_wrist_pose(target)
    m = arm.robot.motions[-1]
    T = arm.table_to_flange(target)
    assert np.allclose(m.target.translation, T.position) and np.allclose(m.target.quaternion, to_xyzw(T.quat))
    # round trip through the frames
    assert arm.flange_to_table(T) == target
    deadline = time.monotonic() + 2.0
    while arm.read_state().moving and time.monotonic() < deadline:
        time.sleep(0.01)
    state = arm.read_state()
    assert np.linalg.norm(state.wrist_pose.position - target.position) < 1e-6
    assert state.wrist_pose.rotation_angle_to(target) < 1e-6


def test_streaming_at_30_hz_preempts(arm):
    p0 = arm.read_state().wrist_pose.position
    for k in range(6):
        arm.command_wrist_pose(Pose3D(p0 + [0.01 * (k + 1), 0, 0], arm.read_state().wrist_pose.quat))
        time.sleep(1 / 30)
    assert len(arm.robot.motions) == 6
    state = arm.read_state()
    assert state.target_pose.position[0] == pytest.approx(p0[0] + 0.06)
    assert state.linear_velocity_m_s.shape == (3,)


def test_reflex_latches_and_recover_rearms(arm):
    arm.robot.inject_reflex("cartesian_reflex")
    p = arm.read_state().wrist_pose
    with pytest.raises(DeviceError, match="reflex.*recover"):
        arm.command_wrist_pose(p)
    assert arm.stopped and arm.robot.has_errors
    with pytest.raises(SafetyError, match="stopped"):
        arm.command_wrist_pose(p)
    arm.recover()
    assert not arm.stopped and not arm.robot.has_errors
    arm.command_wrist_pose(p)


def test_stop_sends_a_stop_motion_and_workspace_is_enforced(arm):
    arm.stop("test")
    assert type(arm.robot.motions[-1]).__name__ == "CartesianStopMotion"
    arm.clear_stop()
    with pytest.raises(SafetyError, match="outside the workspace"):
        arm.command_wrist_pose(Pose3D(np.array([3.0, 0.0, 0.3]), DOWN))


def test_the_driver_runs_the_same_reachability_check_as_the_simulated_arm():
    far = Pose3D(np.array([0.5, 0.0, 0.2]), DOWN)  # 1.05 m from the base: beyond the FR3's reach
    clamp = FrankaArm(FrankaConfig(address="10.0.0.2", base_in_table=BASE, wrist_in_flange=FLANGE),
                      module=make_franky())
    with clamp:
        applied = clamp.command_wrist_pose(far)
        assert clamp.reach.clamps == 1 and applied.position[0] < far.position[0]
    refuse = FrankaArm(FrankaConfig(address="10.0.0.2", base_in_table=BASE, wrist_in_flange=FLANGE,
                                    reach=ArmReachConfig(mode="refuse")), module=make_franky())
    with refuse:
        with pytest.raises(SafetyError, match="beyond the FR3's reach"):
            refuse.command_wrist_pose(far)
        assert refuse.robot.motions == []


def test_a_new_target_held_only_the_other_way_round_is_a_joint_move():
    from hardware.geometry import quat_mul
    from hardware.models.fr3_ik import Fr3Mount

    base = Pose3D(np.array([-0.70, 0.0, 0.0]), np.array([1.0, 0.0, 0.0, 0.0]))  # the simulated rig's
    mount = Fr3Mount().wrist_in_flange()
    home = Pose3D(np.array([-0.35, 0.0, 0.30]), DOWN)
    ee = base.inverse().compose(home).compose(mount.inverse())  # the robot starts at the sim's home pose
    arm = FrankaArm(FrankaConfig(address="10.0.0.2", base_in_table=base, wrist_in_flange=mount),
                    module=make_franky(tuple(ee.position), tuple(to_xyzw(ee.quat))))
    with arm:
        assert np.allclose(arm.read_state().wrist_pose.position, home.position, atol=1e-6)
        half_turn = Pose3D(np.array([-0.17, 0.0, 0.22]), quat_mul(np.array([0.0, 0.0, 0.0, 1.0]), DOWN))
        assert arm.command_wrist_pose(half_turn) == half_turn  # not clamped: reachable the other way round
        assert arm.reach.branch_changes == 1 and arm.reach.clamps == 0
        last = arm.robot.motions[-1]
        assert type(last).__name__ == "JointMotion" and len(last.target) == 7
        nearby = Pose3D(half_turn.position + np.array([0.01, 0.0, 0.0]), half_turn.quat)
        arm.command_wrist_pose(nearby)  # a streamed step in the new branch: Cartesian again
        assert type(arm.robot.motions[-1]).__name__ == "CartesianMotion" and arm.reach.branch_changes == 1
        # the same query the skill asks before a push: a straight path in this branch, and one out of reach
        ahead = Pose3D(nearby.position + np.array([0.08, 0.0, 0.0]), nearby.quat)
        assert arm.can_follow([nearby, ahead]) and not arm.can_follow([nearby, Pose3D(np.array([0.6, 0.0, 0.1]), DOWN)])
        assert arm.reach.clamps == 0 and len(arm.robot.motions) == 2  # a query: nothing moved

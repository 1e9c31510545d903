"""The hand on the simulated FR3: IK servo tracking, reachability clamp/refusal, state snapshots, watches."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from hardware.arm_reach import ArmReach, ArmReachConfig
from hardware.errors import ConfigError, SafetyError
from hardware.geometry import Pose3D, axis_angle_to_quat, quat_mul
from hardware.models.fr3 import Fr3Config
from hardware.models.fr3_ik import Fr3Ik, Fr3IkConfig
from hardware.models.fr3_kinematics import VELOCITY_LIMIT_RAD_S, fr3_forward_kinematics
from hardware.scene import load_scene_text
from hardware.sim import SimWorld, WorldConfig, build_sim
from hardware.sim.arm_servo import ArmWatch
from hardware.sim.config import default_fr3

from .conftest import FINGERS_DOWN, SMALL_SCENE

ARM = WorldConfig(arm="fr3")


@pytest.fixture
def scene():
    return load_scene_text(SMALL_SCENE)


def _settle(rig, seconds: float) -> None:
    for _ in range(int(round(seconds * 30))):
        rig.clock.sleep(1 / 30)


def test_fr3_world_holds_the_home_pose_with_the_hand_on_the_flange(scene):
    floating, arm = SimWorld(scene), SimWorld(scene, ARM)
    assert arm.model.nv == floating.model.nv + 1  # 7 arm joints instead of the hand's 6-DoF free joint
    names = {arm.model.joint(j).name for j in range(arm.model.njnt)}
    assert "hand_free" not in names and {f"fr3_joint{i}" for i in range(1, 8)} <= names
    home = arm.config.home_wrist_pose
    arm.advance(1.0)
    assert np.linalg.norm(arm.wrist_pose().position - home.position) < 1e-3
    assert arm.wrist_pose().rotation_angle_to(home) < 5e-3
    assert arm.is_arm_geom.any() and not np.any(arm.is_arm_geom & arm.is_hand_geom)
    assert arm.arm_contacts() == []


def test_fr3_tracks_a_moving_wrist_target_within_the_joint_speed_limits(scene):
    world, rig = build_sim(scene, ARM, cameras=False)
    watch = ArmWatch(world)
    with rig:
        home = rig.arm.read_state().wrist_pose
        turn = quat_mul(axis_angle_to_quat([0.0, 0.0, 0.6]), home.quat)
        target = Pose3D(home.position + np.array([0.15, 0.12, -0.05]), turn)
        assert rig.arm.command_wrist_pose(target) == target  # reachable: applied as asked
        lag = []
        for _ in range(60):
            rig.clock.sleep(1 / 30)
            watch.observe()
            lag.append(np.linalg.norm(world.wrist_pose().position - world.commanded_wrist_pose().position))
        assert max(lag) < 5e-3  # follows the speed-limited command closely (velocity feedforward)
        assert np.linalg.norm(world.wrist_pose().position - target.position) < 1e-3
        assert world.wrist_pose().rotation_angle_to(target) < 0.01
        assert not rig.arm.read_state().moving
    s = watch.summary()
    assert s["arm_link_contacts"] == 0 and s["arm_limit_hits"] == 0
    assert 0 < s["arm_peak_joint_speed_rad_s"] <= float(VELOCITY_LIMIT_RAD_S.max())
    assert rig.arm.reach.clamps == 0


def test_unreachable_target_is_clamped_on_the_way_and_reported(scene):
    world, rig = build_sim(scene, ARM, cameras=False)
    with rig:
        home = rig.arm.read_state().wrist_pose
        far = Pose3D(np.array([0.45, 0.0, 0.20]), home.quat)  # 1.15 m from the base: beyond the FR3's reach
        applied = rig.arm.command_wrist_pose(far)
        assert rig.arm.reach.clamps == 1
        assert home.position[0] < applied.position[0] < far.position[0]
        _settle(rig, 5.0)
        assert np.linalg.norm(world.wrist_pose().position - applied.position) < 3e-3  # it does hold the clamp


def test_refuse_mode_raises_and_nothing_moves(scene):
    cfg = replace(ARM, arm_reach=ArmReachConfig(mode="refuse"))
    world, rig = build_sim(scene, cfg, cameras=False)
    with rig:
        before = world.wrist_target
        with pytest.raises(SafetyError, match="beyond the FR3's reach"):
            rig.arm.command_wrist_pose(Pose3D(np.array([0.45, 0.0, 0.20]), before.quat))
        assert world.wrist_target == before and rig.arm.reach.refusals == 1


def test_fr3_state_snapshot_replays_bit_exactly(scene):
    world = SimWorld(scene, ARM)
    home = world.wrist_pose()
    world.set_wrist_target(Pose3D(home.position + np.array([0.08, -0.05, -0.04]), home.quat))
    world.step(23)  # mid servo tick
    snap = world.get_state()
    world.step(200)
    first = world.data.qpos.copy()
    world.set_state(snap)
    world.step(200)
    assert np.array_equal(world.data.qpos, first)


def test_base_too_far_from_the_home_pose_is_refused_with_the_base(scene):
    far = replace(default_fr3(), arm=Fr3Config(base_position_m=(-1.6, 0.0, 0.0)))
    with pytest.raises(ConfigError, match=r"base \[-1.6, 0.0, 0.0\].*home wrist pose"):
        SimWorld(scene, replace(ARM, fr3=far))


def test_an_object_in_the_arms_way_counts_as_a_link_contact(scene):
    world = SimWorld(scene, ARM)
    watch = ArmWatch(world)
    m = world.model
    g = int(np.flatnonzero(world.is_arm_geom & (m.geom_contype != 0) & (m.geom_bodyid == m.body("fr3_link4").id))[0])
    p = world.data.geom_xpos[g]
    world.set_object_pose("can", Pose3D(p.copy(), np.array([1.0, 0.0, 0.0, 0.0])))
    world.step(1)
    watch.observe()
    assert any(c.startswith("fr3_link4") and "obj_can" in c for c in world.arm_contacts())
    assert watch.summary()["arm_link_contacts"] == 1


def test_ik_for_a_calibrated_rig_matches_the_forward_kinematics():
    base = Pose3D(np.array([-0.55, 0.1, 0.02]), axis_angle_to_quat([0.0, 0.0, 0.3]))
    mount = Pose3D(np.array([0.0, 0.0, 0.03]), axis_angle_to_quat([0.0, 0.0, np.pi / 4]))
    ik = Fr3Ik(Fr3IkConfig.for_rig(base, mount))
    q = np.array([0.2, -0.3, 0.1, -2.0, 0.05, 1.9, 0.5])
    expected = base.compose(Pose3D.from_matrix(fr3_forward_kinematics(q))).compose(mount)
    got = ik.forward(q)
    assert np.allclose(got.position, expected.position, atol=1e-9) and got.rotation_angle_to(expected) < 1e-6
    sol = ik.solve(expected, q + 0.1)
    assert sol.position_error_m < 1e-3 and sol.rotation_error_rad < 1e-2


def test_arm_reach_config_is_checked():
    with pytest.raises(ConfigError, match="mode"):
        ArmReachConfig(mode="ignore")
    with pytest.raises(ConfigError, match="tolerances"):
        ArmReachConfig(tol_m=float("nan"))
    reach = ArmReach(Fr3IkConfig())
    ok = reach.check(Pose3D(np.array([0.4, 0.0, 0.3]), FINGERS_DOWN))
    assert ok.reachable and ok.position_error_m < 2e-3


def test_hand_turns_near_half_a_turn_are_reached_by_a_joint_move_the_other_way_round(scene):
    import math

    world, rig = build_sim(scene, ARM, cameras=False)
    with rig:
        home = rig.arm.read_state().wrist_pose
        for yaw_deg in (150, -150, 170, -120):  # joint 7's short way round runs into its limit
            target = Pose3D(np.array([-0.17, 0.0, 0.22]),
                            quat_mul(axis_angle_to_quat(np.array([0.0, 0.0, math.radians(yaw_deg)])), home.quat))
            assert rig.arm.command_wrist_pose(target) == target
            _settle(rig, 4.0)
            assert np.linalg.norm(world.wrist_pose().position - target.position) < 2e-3, yaw_deg
            assert world.wrist_pose().rotation_angle_to(target) < 0.02 and not rig.arm.read_state().moving
        assert rig.arm.reach.branch_changes >= 1 and rig.arm.reach.clamps == 0
        back = Pose3D(np.array([-0.17, 0.0, 0.22]), home.quat)
        rig.arm.command_wrist_pose(back)
        snap = world.get_state()  # a state taken during a move replays bit-exactly
        world.step(40)
        mid = world.data.qpos.copy()
        world.set_state(snap)
        world.step(40)
        assert np.array_equal(world.data.qpos, mid)


def test_an_infeasible_ik_step_holds_instead_of_raising():
    ik = Fr3Ik(Fr3IkConfig())
    q = ik.rest_rad.copy()
    q[3] = -3.2  # beyond joint 4's range: no step can keep every limit
    target = ik.forward(ik.rest_rad)
    held = ik.step(q, target, 1 / 30)
    assert np.all(np.isfinite(held))
    sol = ik.solve(target, q, 5)
    assert np.all(np.isfinite(sol.q_rad)) and sol.iterations <= 5


def test_a_joint_move_may_not_sweep_the_hand_down_or_out_of_the_workspace():
    reach = ArmReach(WorldConfig().fr3_at_rest((1.0, 0.8))[0])  # the simulated rig's rest posture
    home = reach.ik.forward(reach.ik.rest_rad)
    turn = reach.ik.rest_rad.copy()
    turn[6] += 1.5  # joint 7 only: the wrist turns in place
    assert reach._sweep_ok(turn, reach.ik.forward(turn))
    dip = reach.ik.rest_rad.copy()
    dip[1] += 0.9  # the shoulder leans forward: the hand sweeps down, far below both ends of a level move
    assert not reach._sweep_ok(dip, home)


def test_a_streamed_path_is_followed_only_within_one_posture_branch():
    import math

    reach = ArmReach(WorldConfig().fr3_at_rest((1.0, 0.8))[0])
    home = reach.ik.forward(reach.ik.rest_rad)

    def turned(yaw_deg: float, dx: float = 0.0) -> Pose3D:
        return Pose3D(home.position + np.array([dx, 0.0, 0.0]),
                      quat_mul(axis_angle_to_quat(np.array([0.0, 0.0, math.radians(yaw_deg)])), home.quat))

    assert reach.can_follow([home, turned(0, 0.1), turned(30, 0.1)])
    # every pose is held, but turning the hand on by 240 deg while pushing runs out of joint range
    far_turn = [turned(yaw) for yaw in range(0, 241, 40)]
    assert all(reach.reachable(p) for p in far_turn) and not reach.can_follow(far_turn)
    assert reach.can_follow(far_turn[:4]) and reach.can_follow(far_turn[-2:])
    assert not reach.can_follow([home, turned(0, 1.0)])  # beyond the arm's reach
    assert reach.can_follow([]) and reach.clamps == 0 and reach.branch_changes == 0


def test_a_floating_wrist_follows_any_path_inside_its_workspace(scene):
    world, rig = build_sim(scene, WorldConfig(), cameras=False)
    with rig:
        home = rig.arm.read_state().wrist_pose
        inside = Pose3D(home.position + np.array([0.1, 0.05, 0.0]), home.quat)
        outside = Pose3D(np.array([5.0, 0.0, 0.2]), home.quat)
        assert rig.arm.can_follow([home, inside]) and not rig.arm.can_follow([home, outside])


def test_the_ik_keeps_the_flange_off_the_forearm():
    import mujoco

    cfg, rest = WorldConfig(arm="fr3").fr3_at_rest((1.0, 0.8))
    ik = Fr3Ik(cfg)
    m, d = ik.model, mujoco.MjData(ik.model)
    pairs = ik.limits_static[-1].geom_id_pairs
    names = {tuple(sorted((m.geom(a).name, m.geom(b).name))) for a, b in pairs}
    assert ("fr3_link5_forearm", "fr3_link7_flange") in names
    assert not any(n1.startswith("fr3_link6") and n2.startswith("fr3_link5") for n1, n2 in names)  # neighbours

    def clearance(q):
        d.qpos[:] = q
        mujoco.mj_forward(m, d)
        return min(mujoco.mj_geomDistance(m, d, a, b, 1.0, None) for a, b in pairs)

    folded = rest.q_rad.copy()
    folded[5] = 4.2  # joint 6 folded this far, the flange is inside the forearm
    assert clearance(folded) < 0
    sol = ik.solve(ik.forward(folded), rest.q_rad, 200)
    assert clearance(sol.q_rad) > 0 and sol.position_error_m > 0.01  # it stops short of the fold
    q = rest.q_rad.copy()
    for _ in range(120):  # the servo's steps towards it stop short as well, nearer the clearance asked for
        q = ik.step(q, ik.forward(folded), 1 / 30)
    assert clearance(q) >= cfg.self_clearance_m / 2

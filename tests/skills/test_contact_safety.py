"""Contact feasibility (collision-free candidates) and the self-collision filter on hand commands."""

from __future__ import annotations

import numpy as np
import pytest

from dexmove_app.rig import SimRigSettings, build_sim_rig
from dexmove_app.synthesis.hand_clearance import HandClearance, Penetration
from dexmove_app.synthesis.self_collision import SelfCollisionGuard
from hardware.geometry import mat_to_quat, mat_to_rot6d, quat_to_mat
from skills import get_skill

DOWN = quat_to_mat(np.array([0.0, 1.0, 0.0, 0.0]))
POSTURE = np.zeros(16)
POSTURE[12] = 0.7


def _qpos(wrist, a_hand=POSTURE):
    return np.concatenate([wrist, mat_to_quat(DOWN), a_hand])


def _box_cloud(centre, half, n=600, seed=0):
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-1, 1, (n, 3))
    face = rng.integers(0, 3, n)
    pts[np.arange(n), face] = np.sign(pts[np.arange(n), face])
    return pts * half + centre


def test_clearance_sees_links_inside_the_object_and_fingertips_pressing_it():
    hc = HandClearance()
    wrist = np.array([0.0, 0.0, 0.35])
    hc.hand.forward(_qpos(wrist))
    tips = hc.hand.tips()
    far = _box_cloud(np.array([0.5, 0.5, 0.03]), np.array([0.05, 0.05, 0.03]))
    assert hc.penetration(_qpos(wrist), far) == Penetration(0.0, 0.0)
    # a point 7 mm below the index tip site (the end of its 12 mm capsule's axis; the fingers point down):
    # 5 mm inside the fingertip, clear of every link
    pen = hc.penetration(_qpos(wrist), (tips[0] + np.array([0.0, 0.0, -0.007]))[None])
    assert abs(pen.tips_m - 0.005) < 1e-6 and pen.links_m == 0.0
    # the object's top under the palm: the hand lowered into it
    palm_height = np.array([0.0, 0.0, 0.35 - 0.05])
    pen = hc.penetration(_qpos(wrist), _box_cloud(palm_height, np.array([0.04, 0.04, 0.02])))
    assert pen.links_m > 0.005


def test_a_colliding_candidate_is_skipped_and_the_least_colliding_kept_when_all_collide():
    world, rig = build_sim_rig(SimRigSettings(cameras=False))
    with rig:
        sk = get_skill("move_object_to_pose", contact=object(), force=object(), policy=object())
        cloud = _box_cloud(np.array([0.0, 0.0, 0.03]), np.array([0.05, 0.05, 0.03]))
        row = lambda z: np.concatenate([POSTURE, mat_to_rot6d(DOWN), [0.0, 0.0, z]])  # noqa: E731
        # fingers 8 cm into the box, fingers and tips into it, hand above it
        deep, deeper, clear = row(0.20), row(0.22), row(0.40)
        a_hand, pose = sk._pick_feasible(rig, np.stack([deep, clear, deeper]), cloud)
        assert abs(pose.position[2] - 0.40) < 1e-9  # the only collision-free one
        _, pose = sk._pick_feasible(rig, np.stack([deeper, deep]), cloud)
        assert abs(pose.position[2] - 0.20) < 1e-9  # none is free: the one least deep in the object
        _, pose = sk._pick_feasible(rig, np.stack([deeper, clear]), None)  # no cloud: no collision check
        assert pose is not None


def test_self_collision_filter_spreads_touching_fingers_and_leaves_clear_postures_alone():
    g = SelfCollisionGuard()
    clear = POSTURE.copy()
    np.testing.assert_array_equal(g.filter(clear, 0.006), clear)
    touching = POSTURE.copy()  # middle and ring flexed differently, ring abducted towards the middle
    touching[0], touching[1:4] = -0.2, [1.0, 0.35, 0.74]
    touching[4], touching[5:8] = -0.01, [1.0, 0.35, 0.74]
    touching[8], touching[9:12] = 0.2, [1.28, 0.16, 0.44]
    assert g.clearance(touching) < 0
    out = g.filter(touching, 0.006)
    assert g.clearance(out) >= 0.006
    flexion = [j for j in range(16) if j not in (0, 4, 8, 12, 13)]
    np.testing.assert_array_equal(out[flexion], touching[flexion])  # only the abduction joints move
    assert np.abs(out - touching).max() <= 0.3 + 1e-9


def test_clearance_reports_links_below_the_table_top():
    hc = HandClearance()
    far = _box_cloud(np.array([0.5, 0.5, 0.03]), np.array([0.05, 0.05, 0.03]))
    high, low = _qpos(np.array([0.0, 0.0, 0.35])), _qpos(np.array([0.0, 0.0, 0.15]))
    assert hc.penetration(high, far, table_margin_m=0.005).table_m == 0.0
    below = hc.penetration(low, far, table_margin_m=0.005).table_m
    assert below > 0.02  # the fingers reach about 20 cm below the wrist
    assert hc.penetration(low, far, table_margin_m=0.015).table_m == pytest.approx(below + 0.01)
    assert hc.penetration(low, far, table_margin_m=-np.inf).table_m == 0.0  # not checked


def _touching():
    q = POSTURE.copy()  # middle and ring flexed differently, ring abducted towards the middle
    q[0], q[1:4] = -0.2, [1.0, 0.35, 0.74]
    q[4], q[5:8] = -0.01, [1.0, 0.35, 0.74]
    q[8], q[9:12] = 0.2, [1.28, 0.16, 0.44]
    return q


def test_the_reflex_spreads_fingers_that_the_contact_deflected_together():
    sk = get_skill("move_object_to_pose", contact=object(), force=object(), policy=object())
    g = SelfCollisionGuard()
    none = np.zeros(16)
    np.testing.assert_array_equal(sk._reflex(POSTURE, none), none)  # measured clear: no offset
    measured = _touching()
    offset = sk._reflex(measured, none)
    flexion = [j for j in range(16) if j not in (0, 4, 8, 12, 13)]
    assert np.abs(offset).max() > 0.01 and np.all(offset[flexion] == 0)
    assert g.clearance(measured + offset) > g.clearance(measured) + 0.005
    # the offset accumulates while the fingers stay deflected, and is bounded
    again = sk._reflex(measured, offset)
    assert np.abs(again).sum() > np.abs(offset).sum() and np.abs(again).max() <= 0.3 + 1e-9
    off = get_skill("move_object_to_pose", contact=object(), force=object(), policy=object(),
                    self_collision_reflex_m=0.0)
    np.testing.assert_array_equal(off._reflex(measured, none), none)


def test_a_tilting_object_ends_the_push_before_it_topples():
    from dataclasses import replace as dc_replace

    from skills.observation import Observer

    world, rig = build_sim_rig(SimRigSettings(cameras=False))
    with rig:
        sk = get_skill("move_object_to_pose", contact=object(), force=object(), policy=object())
        obs = Observer(rig, "large can").read()
        assert sk._failure(obs) == ""
        assert sk._failure(dc_replace(obs, obj_tilt_rad=np.radians(15.0))) == "tilting"
        assert sk._failure(dc_replace(obs, obj_tilt_rad=np.radians(30.0))) == "toppled"


def test_the_wrist_crosses_over_a_tall_object_above_its_top():
    from hardware.geometry import Pose3D
    from skills.base import SkillContext
    from skills.motion import move_wrist
    from skills.move_object_to_pose import WRIST_TO_TIP_M

    world, rig = build_sim_rig(SimRigSettings(cameras=False))
    with rig:
        sk = get_skill("move_object_to_pose", contact=object(), force=object(), policy=object())
        trail = []
        ctx = SkillContext("test", rig, lambda e: trail.append(rig.arm.read_state().wrist_pose.position.copy())
                           if e.kind == "step" else None, None)
        quat = mat_to_quat(DOWN)
        assert move_wrist(rig, ctx, Pose3D(np.array([-0.3, 0.0, 0.2]), quat), timeout_s=4.0, tol_m=0.01)
        trail.clear()
        clear_z = 0.12 + WRIST_TO_TIP_M + 0.03  # a 12 cm can's top, the fingers, the margin
        above = Pose3D(np.array([0.2, 0.1, 0.3]), quat)  # the waypoint on the far side of the can
        sk._transit(rig, ctx, above, clear_z)
        trail = np.array(trail)
        end = rig.arm.read_state().wrist_pose.position
        assert np.linalg.norm(end[:2] - above.position[:2]) < 0.025 and end[2] > clear_z - 0.02
        crossing = np.linalg.norm(trail[:, :2] - [-0.3, 0.0], axis=1) > 0.02
        assert crossing.any() and trail[crossing, 2].min() > clear_z - 0.015  # rose first, then across
        start = rig.arm.read_state().wrist_pose.position.copy()
        sk._transit(rig, ctx, Pose3D(np.array([0.0, 0.0, 0.5]), quat), clear_z)  # waypoint high enough
        np.testing.assert_allclose(rig.arm.read_state().wrist_pose.position, start, atol=1e-3)

"""mink IK of eq. (1)-(2) (contact) and eq. (7)-(8) (trajectory) on the kinematic hand."""

from __future__ import annotations

import numpy as np
import pytest

from dexmove.hand_model import KinematicHand
from dexmove.hand_model.ik import HandIK, TrajectoryIKConfig
from dexmove.synthesis.config import ContactConfig
from dexmove.synthesis.contact import PRE_POSTURE_RAD
from dexmove.synthesis.trajectory import rigid_tips
from hardware import allegro
from hardware.allegro import FINGERS_DOWN_QUAT
from hardware.geometry import Pose3D

WRIST = Pose3D(np.array([-0.1, 0.05, 0.24]), np.array(FINGERS_DOWN_QUAT))


@pytest.fixture(scope="module")
def ik() -> HandIK:
    return HandIK()


def test_kinematic_hand_matches_the_simulated_hand():
    from hardware.scene import load_default_scene
    from hardware.sim import SimWorld

    world = SimWorld(load_default_scene())
    q = allegro.clip_to_limits(PRE_POSTURE_RAD + 0.2)
    world.teleport_wrist(WRIST)
    world.data.qpos[world.hand_qadr] = q
    import mujoco

    mujoco.mj_forward(world.model, world.data)
    kin = KinematicHand.build()
    np.testing.assert_allclose(kin.tips(kin.qpos_of(WRIST, q)), world.tip_positions(), atol=1e-6)
    np.testing.assert_allclose(kin.dips(), world.dip_positions(), atol=1e-6)


def test_contact_ik_reaches_reachable_targets_and_aligns_the_fingertips(ik):
    rng = np.random.default_rng(0)
    contact = np.array([True, True, True, False])
    for _ in range(4):
        flex = np.r_[np.tile([0.0, 0.5, 0.4, 0.3], 3), np.zeros(4)]
        a_true = allegro.clip_to_limits(PRE_POSTURE_RAD + flex + rng.uniform(-0.3, 0.3, 16))
        targets = ik.hand.tips(ik.hand.qpos_of(WRIST, a_true))
        d_hat = ik.hand.tip_directions() + rng.normal(0, 0.02, (4, 3))  # reachable directions, slightly noisy
        res = ik.solve_contact(WRIST, PRE_POSTURE_RAD, targets, d_hat, contact, ContactConfig().w_pinch, ContactConfig().ik_iterations)
        assert np.all(res.tip_error_m[contact] <= 0.002), res.tip_error_m
        assert np.all(res.align_cos[contact] >= 0.99), res.align_cos
        wrist, a = ik.hand.split(res.qpos)
        np.testing.assert_allclose(wrist.position, WRIST.position, atol=1e-9)  # eq. (1): the wrist is given
        np.testing.assert_allclose(a[12:], PRE_POSTURE_RAD[12:], atol=1e-3)  # the free thumb stays put
        assert np.all(a >= allegro.JOINT_LOWER_RAD - 1e-6) and np.all(a <= allegro.JOINT_UPPER_RAD + 1e-6)


def test_l_region_turns_the_fingertip_towards_d_hat(ik):
    """With the same reachable position target, w_pinch decides where d_TIP points."""
    a_true = allegro.clip_to_limits(PRE_POSTURE_RAD + np.r_[np.tile([0.0, 0.7, 0.2, 0.1], 3), np.zeros(4)])
    targets = ik.hand.tips(ik.hand.qpos_of(WRIST, a_true))
    d_true = ik.hand.tip_directions()
    contact = np.array([True, True, True, False])
    res = ik.solve_contact(WRIST, allegro.clip_to_limits(PRE_POSTURE_RAD + 0.3), targets, d_true, contact,
                           ContactConfig().w_pinch, ContactConfig().ik_iterations)
    assert np.all(res.align_cos[:3] > 0.995)
    assert np.all(res.tip_error_m[:3] < 0.002)


def test_trajectory_ik_tracks_a_rigid_plan_and_regularises_the_wrist(ik):
    q0 = ik.hand.qpos_of(WRIST, allegro.clip_to_limits(PRE_POSTURE_RAD + np.r_[np.tile([0, 0.4, 0.3, 0.2], 3),
                                                                                np.zeros(4)]))
    tips0 = ik.hand.tips(q0)
    T = 40
    path = np.column_stack([np.linspace(0, 0.15, T), np.zeros(T), np.linspace(0, 0.4, T)])
    plan = rigid_tips(path, tips0, np.array([0.05, 0.05]), 0.0)
    qpos, err = ik.solve_trajectory(q0, plan, TrajectoryIKConfig())
    assert qpos.shape == (T, 23) and err.shape == (T,)
    assert err.max() <= TrajectoryIKConfig().tol_m
    steps = np.linalg.norm(np.diff(qpos[:, :3], axis=0), axis=1)
    assert steps.max() < 0.02  # smooth wrist: no jumps between frames
    q_fixed, err_fixed = ik.solve_trajectory(q0, plan, TrajectoryIKConfig(), wrist_only=True)
    np.testing.assert_allclose(q_fixed[:, 7:], np.repeat(q0[None, 7:], T, 0), atol=1e-9)  # fingers locked
    assert err_fixed.max() <= TrajectoryIKConfig().tol_m  # a rigid plan is a pure wrist motion

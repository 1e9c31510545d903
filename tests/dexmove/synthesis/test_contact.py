"""Contact establishment: kept contacts touch the object without penetration; rejected ones really
penetrate or self-collide; the surface geometry is right."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dexmove.hand_model.ik import HandIK
from dexmove.synthesis.config import ContactConfig, ObjectSourceConfig
from dexmove.synthesis.contact import R_TIP, classify_placement, establish_contacts, nearest_surface
from dexmove.synthesis.geometry import ObjectGeometry
from dexmove.synthesis.instances import draw_instance
from dexmove.synthesis.simulation import UnitWorld
from hardware.geometry import Pose2D, Pose3D
from hardware.scene import BoxObject, CylinderObject, load_default_scene


@pytest.fixture(scope="module")
def setup():
    rng = np.random.default_rng([0, 3])
    cfg = ObjectSourceConfig(scene="default", procedural_fraction=0.0)
    inst = draw_instance(rng, cfg)
    while inst.obj.name not in ("book", "keyboard"):
        inst = draw_instance(rng, cfg)
    uw = UnitWorld(inst)
    ik = HandIK()
    contacts, stats = establish_contacts(np.random.default_rng(5), inst, uw, ik, ContactConfig(candidates=24))
    assert contacts, stats
    return inst, uw, ik, contacts, stats


def test_kept_contacts_touch_the_object_without_penetrating(setup):
    inst, uw, ik, contacts, stats = setup
    cfg = ContactConfig()
    assert stats.valid >= len(contacts) and stats.candidates == 24
    obj0 = Pose2D(0.0, 0.0, inst.yaw_rad)
    for c in contacts:
        assert c.touching.sum() >= cfg.min_fingers
        gap = np.linalg.norm(c.tips - c.surface, axis=1) - R_TIP
        assert np.all(np.abs(gap[c.touching]) <= cfg.tol_m + 1e-6)  # the caps sit on the surface
        assert np.all(c.tips[c.touching, 2] >= cfg.min_tip_height_m - 1e-3)  # mid-height or lower, above the table
        assert classify_placement(uw, obj0, c.wrist, c.a_hand, cfg) == "ok"
        # the fingertips are behind the object, against the push heading
        u = np.array([math.cos(c.heading), math.sin(c.heading)])
        assert np.all(c.tips[c.touching, :2] @ u < 0.0)


def test_rejected_placements_really_penetrate_or_self_collide(setup):
    inst, uw, ik, contacts, _ = setup
    cfg = ContactConfig()
    obj0 = Pose2D(0.0, 0.0, inst.yaw_rad)
    c = contacts[0]
    u = np.array([math.cos(c.heading), math.sin(c.heading), 0.0])
    pushed_in = Pose3D(c.wrist.position + 0.03 * u, c.wrist.quat)
    assert classify_placement(uw, obj0, pushed_in, c.a_hand, cfg) == "penetration"
    assert uw.hand_penetration()[0] > cfg.max_penetration_m
    assert uw.world.max_penetration()[0] > cfg.max_penetration_m  # MuJoCo agrees
    # index and middle fingers spread into each other
    a = c.a_hand.copy()
    verdicts = []
    for sign in (1.0, -1.0):
        a[0], a[4] = sign * 0.47, -sign * 0.47
        lifted = Pose3D(c.wrist.position + np.array([0, 0, 0.2]), c.wrist.quat)  # away from everything else
        verdicts.append(classify_placement(uw, obj0, lifted, a, cfg))
        if verdicts[-1] == "self_collision":
            assert uw.world.self_collisions(min_penetration_m=1e-4)  # MuJoCo lists the hand-hand contact
    assert "self_collision" in verdicts


def test_nearest_surface_points_of_primitives():
    rng = np.random.default_rng(0)
    box = BoxObject(name="b", size=(0.2, 0.1, 0.04), mass=0.3, pose=(0, 0, 0))
    geo = ObjectGeometry.of(box)
    p = np.array([[0.3, 0.0, 0.0], [0.0, -0.2, 0.01], [0.15, 0.1, 0.05]])
    np.testing.assert_allclose(geo.closest(p), [[0.1, 0.0, 0.0], [0.0, -0.05, 0.01], [0.1, 0.05, 0.02]])
    can = ObjectGeometry.of(CylinderObject(name="c", size=(0.05, 0.1), mass=0.2, pose=(0, 0, 0)))
    np.testing.assert_allclose(can.distance(np.array([[0.1, 0.0, 0.0], [0.0, 0.0, 0.08]])), [0.05, 0.03])
    pts = geo.sample_surface(rng, 512)
    assert pts.shape == (512, 3)
    assert np.all(geo.distance(pts * 1.0001) < 1e-4)  # on the surface
    assert np.all(pts[:, 2] > -0.02 + 1e-5)  # not on the face resting on the table


def test_mesh_nearest_points_lie_on_the_mouse():
    mouse = load_default_scene().object("mouse")
    geo = ObjectGeometry.of(mouse)
    rng = np.random.default_rng(1)
    dirs = rng.normal(size=(20, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    far = dirs * 0.2
    q = geo.closest(far)
    d = np.linalg.norm(far - q, axis=1)
    samples = geo.sample_surface(rng, 4000, skip_bottom=False)
    brute = np.min(np.linalg.norm(far[:, None] - samples[None], axis=2), axis=1)
    assert np.all(d <= brute + 5e-4)  # at most as far as the best of 4000 surface samples (+ 0.5 mm)
    assert np.all(d >= brute - 0.004)  # and on the surface, not inside the mesh
    assert np.all(geo.distance(q * 0.999) < 1e-9)  # just inside the surface point: inside the solid


def test_nearest_surface_in_the_table_frame(setup):
    inst = setup[0]
    p = np.array([[0.0, 0.0, 0.5]])  # straight above the object
    q = nearest_surface(inst, p)
    assert q[0, 2] == pytest.approx(inst.geometry.height_m, abs=1e-9)


def test_moving_the_hand_away_from_the_object_is_not_an_admissible_direction(setup):
    from dexmove.synthesis.config import DirectionConfig
    from dexmove.synthesis.directions import sample_angles, test_direction

    inst, uw, _, contacts, _ = setup
    cfg = DirectionConfig(test_distance_m=0.1)
    for c in contacts:
        assert test_direction(uw, inst, c, c.heading + math.pi, cfg) is None
    angles = sample_angles(np.random.default_rng(0), 0.3, 5)
    assert np.all(np.abs(angles - 0.3) <= math.radians(80) + 1e-12) and np.all(np.diff(angles) > 0)


def test_a_replay_that_does_not_move_the_object_fails(setup):
    from dexmove.synthesis.config import ReplayConfig
    from dexmove.synthesis.replay import replay
    from dexmove.synthesis.trajectory import Plan

    inst, uw, _, contacts, _ = setup
    c = contacts[0]
    T = 12
    path = np.tile([0.0, 0.0, inst.yaw_rad], (T, 1))
    plan = Plan(path, np.repeat(c.tips[None], T, 0), np.zeros((T, 4)), np.repeat(c.qpos[None], T, 0), 0.0)
    far = Pose2D(0.1, 0.0, inst.yaw_rad)
    rep = replay(uw, plan, far, ReplayConfig())
    assert not rep.success and rep.reason == "position"
    assert rep.final_error[0] == pytest.approx(0.1, abs=0.01)
    assert rep.arrays["tactile"].shape == (T, 4, 33, 4)
    assert rep.arrays["force"].max() < 1e-3  # caps resting on the surface: (almost) no indentation
    here = replay(uw, plan, Pose2D(0.0, 0.0, inst.yaw_rad), ReplayConfig())
    assert here.success and here.reason == "ok"

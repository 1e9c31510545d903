"""Contact feasibility (collision-free candidates) and the self-collision filter on hand commands."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dexmove.hand_model import HandClearance, Penetration, SelfCollisionGuard
from hardware.geometry import mat_to_quat, mat_to_rot6d, quat_to_mat
from skills import get_skill
from skills.dexmove.candidates import pick_contact
from skills.dexmove.checks import tilt_outcome
from skills.dexmove.contact import close_in, transit

DOWN = quat_to_mat(np.array([0.0, 1.0, 0.0, 0.0]))
POSTURE = np.zeros(16)
POSTURE[12] = 0.7


def _pick(sk, rig, cands, cloud=None, neighbours=None):
    """The chosen candidate's (A_hand, wrist pose), or None."""
    c = pick_contact(rig, cands, sk.config, cloud, neighbours)
    return None if c is None else (c.a_hand, c.wrist_pose)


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


def test_a_colliding_candidate_is_skipped_and_the_least_colliding_kept_when_all_collide(sim):
    world, rig = sim
    sk = get_skill("move_object_to_pose", contact=object(), force=object(), policy=object())
    cloud = _box_cloud(np.array([0.0, 0.0, 0.03]), np.array([0.05, 0.05, 0.03]))
    row = lambda z: np.concatenate([POSTURE, mat_to_rot6d(DOWN), [0.0, 0.0, z]])  # noqa: E731
    # fingers 8 cm into the box, fingers and tips into it, hand above it
    deep, deeper, clear = row(0.20), row(0.22), row(0.40)
    a_hand, pose = _pick(sk, rig, np.stack([deep, clear, deeper]), cloud)
    assert abs(pose.position[2] - 0.40) < 1e-9  # the only collision-free one
    _, pose = _pick(sk, rig, np.stack([deeper, deep]), cloud)
    assert abs(pose.position[2] - 0.20) < 1e-9  # none is free: the one least deep in the object
    _, pose = _pick(sk, rig, np.stack([deeper, clear]), None)  # no cloud: no collision check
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
    np.testing.assert_array_equal(sk.safety.reflex(POSTURE, none), none)  # measured clear: no offset
    measured = _touching()
    offset = sk.safety.reflex(measured, none)
    flexion = [j for j in range(16) if j not in (0, 4, 8, 12, 13)]
    assert np.abs(offset).max() > 0.01 and np.all(offset[flexion] == 0)
    assert g.clearance(measured + offset) > g.clearance(measured) + 0.005
    # the offset accumulates while the fingers stay deflected, and is bounded
    again = sk.safety.reflex(measured, offset)
    assert np.abs(again).sum() > np.abs(offset).sum() and np.abs(again).max() <= 0.3 + 1e-9
    off = get_skill("move_object_to_pose", contact=object(), force=object(), policy=object(),
                    self_collision_reflex_m=0.0)
    np.testing.assert_array_equal(off.safety.reflex(measured, none), none)


def test_a_tilting_object_ends_the_push_before_it_topples(sim):

    from skills.observation import Observer

    world, rig = sim
    sk = get_skill("move_object_to_pose", contact=object(), force=object(), policy=object())
    obs = Observer(rig, "large can").read()
    assert tilt_outcome(obs.obj_tilt_rad, sk.config) is None
    assert tilt_outcome(np.radians(15.0), sk.config) == "tilting"
    assert tilt_outcome(np.radians(30.0), sk.config) == "toppled"


def test_the_wrist_crosses_over_a_tall_object_above_its_top(sim):
    from hardware.geometry import Pose3D
    from skills.base import SkillContext
    from skills.dexmove.candidates import MAX_WRIST_TO_TIP_M
    from skills.motion import move_wrist

    world, rig = sim
    get_skill("move_object_to_pose", contact=object(), force=object(), policy=object())  # builds with any planners
    trail = []
    ctx = SkillContext("test", rig, lambda e: trail.append(rig.arm.read_state().wrist_pose.position.copy())
                       if e.kind == "step" else None, None)
    quat = mat_to_quat(DOWN)
    assert move_wrist(rig, ctx, Pose3D(np.array([-0.3, 0.0, 0.2]), quat), timeout_s=4.0, tol_m=0.01)
    trail.clear()
    clear_z = 0.12 + MAX_WRIST_TO_TIP_M + 0.03  # a 12 cm can's top, the fingers, the margin
    above = Pose3D(np.array([0.2, 0.1, 0.3]), quat)  # the waypoint on the far side of the can
    transit(rig, ctx, above, clear_z)
    trail = np.array(trail)
    end = rig.arm.read_state().wrist_pose.position
    assert np.linalg.norm(end[:2] - above.position[:2]) < 0.025 and end[2] > clear_z - 0.02
    crossing = np.linalg.norm(trail[:, :2] - [-0.3, 0.0], axis=1) > 0.02
    assert crossing.any() and trail[crossing, 2].min() > clear_z - 0.015  # rose first, then across
    start = rig.arm.read_state().wrist_pose.position.copy()
    transit(rig, ctx, Pose3D(np.array([0.0, 0.0, 0.5]), quat), clear_z)  # waypoint high enough
    np.testing.assert_allclose(rig.arm.read_state().wrist_pose.position, start, atol=1e-3)


def test_the_hand_turns_to_the_approach_orientation_before_coming_down(sim):
    """A quarter turn of the wrist between two contacts happens at the transit height, with the fingers
    already in their contact posture: a hand still turning lower down sweeps its fingers through a can."""
    from hardware.geometry import Pose3D, rot_z
    from skills.base import SkillContext
    from skills.dexmove.candidates import MAX_WRIST_TO_TIP_M
    from skills.dexmove.contact import TRANSIT_TURN_TOL_RAD
    from skills.motion import move_wrist

    world, rig = sim
    ctx = SkillContext("test", rig, lambda e: None, None)
    assert move_wrist(rig, ctx, Pose3D(np.array([0.0, 0.1, 0.25]), mat_to_quat(DOWN)), timeout_s=4.0, tol_m=0.01)
    turned = Pose3D(np.array([0.05, 0.1, 0.3]), mat_to_quat(rot_z(math.pi / 2) @ DOWN))
    posture = rig.hand.read_state().targets_rad + 0.1
    clear_z = 0.09 + MAX_WRIST_TO_TIP_M + 0.03
    transit(rig, ctx, turned, clear_z, posture)
    here = rig.arm.read_state().wrist_pose
    assert here.position[2] > clear_z - 0.02  # still up there ...
    assert here.rotation_angle_to(turned) <= TRANSIT_TURN_TOL_RAD + 1e-6  # ... and turned already
    np.testing.assert_allclose(rig.hand.read_state().targets_rad, posture, atol=1e-6)


def test_an_object_the_cameras_cannot_see_is_looked_at_again_with_the_hand_aside(sim, monkeypatch):
    """Too few points in the cameras' views (the lifted hand over a low object): the hand steps aside,
    out of the lines of sight, and the cloud is taken again; a second miss is the caller's error."""
    import skills.dexmove.contact as contact_mod
    from hardware.errors import ObjectNotVisibleError
    from skills.base import SkillContext
    from skills.observation import Observer

    world, rig = sim
    sk = get_skill("move_object_to_pose", contact=object(), force=object(), policy=object())
    ctx = SkillContext("test", rig, lambda e: None, None)
    calls, cloud = [], np.zeros((8, 3), np.float32)

    def hidden_once(rig_, name, obs, seed=0):
        calls.append(rig_.arm.read_state().wrist_pose.position.copy())
        if len(calls) == 1:
            raise ObjectNotVisibleError(f"object {name!r}: only 3 points left after filtering")
        return cloud

    monkeypatch.setattr(contact_mod, "object_cloud", hidden_once)
    observer = Observer(rig, "mouse")
    obs, got = sk.contact_step._perceive(rig, ctx, "mouse", observer, seed=0)
    assert got is cloud and len(calls) == 2
    mouse = world.object_pose("mouse").position[:2]
    assert np.linalg.norm(calls[1][:2] - mouse) >= sk.config.uncover_m - 0.02  # looked again from aside
    calls.clear()
    monkeypatch.setattr(contact_mod, "object_cloud", lambda *a, **k: (_ for _ in ()).throw(
        ObjectNotVisibleError("still hidden")))
    with pytest.raises(ObjectNotVisibleError, match="still hidden"):
        sk.contact_step._perceive(rig, ctx, "mouse", observer, seed=0)
    # the contact step ends the run there, failed with the reason, without latching the robot's stop
    from skills import MoveGoal
    from skills.dexmove.state import RunState

    run = RunState(start=observer.read().obj_pose2d, goal=MoveGoal(object="mouse", x=0.0, y=0.0), t0=rig.clock.now())
    assert sk.contact_step.run(rig, ctx, "mouse", observer, run) == "none"
    assert run.reason.startswith("object_lost: the cameras see too little of 'mouse'")
    assert not rig.arm.stopped


def _beside_the_large_can(rig, ctx, gap_m):
    """Put the middle fingertip ``gap_m`` from the large can's side at mid height; returns the wrist
    position, the observer and the can's cloud (N, 3)."""
    from dexmove.hand_model import kinematic_hand
    from hardware.allegro import FINGERTIP_RADIUS_M
    from hardware.geometry import Pose3D
    from skills.motion import move_wrist
    from skills.observation import Observer

    quat = mat_to_quat(DOWN)
    hand = kinematic_hand()
    middle = hand.tips(hand.qpos_of(Pose3D(np.zeros(3), quat), POSTURE))[1]
    wrist = np.array([0.19 - 0.05 - FINGERTIP_RADIUS_M - gap_m, -0.2, 0.06]) - middle
    rig.hand.command_positions(POSTURE)
    move_wrist(rig, ctx, Pose3D(wrist + [0.0, 0.0, 0.15], quat), timeout_s=6.0, tol_m=0.005)
    move_wrist(rig, ctx, Pose3D(wrist, quat), timeout_s=4.0, tol_m=0.002)
    rng = np.random.default_rng(0)
    a, z = rng.uniform(0, 2 * np.pi, 800), rng.uniform(0.0, 0.12, 800)
    cloud = np.column_stack([0.19 + 0.05 * np.cos(a), -0.2 + 0.05 * np.sin(a), z])
    return rig.arm.read_state().wrist_pose.position.copy(), Observer(rig, "large can"), cloud


def test_the_hand_closes_in_on_an_object_that_no_finger_touches_after_the_descent(sim):
    """Here the middle fingertip meets the can with the back of its cap (120 deg from the sensor axis,
    outside the gel): the sensor reports nothing, and the approach stops because the can starts to move."""
    from skills.base import SkillContext

    world, rig = sim
    sk = get_skill("move_object_to_pose", contact=object(), force=object(), policy=object())
    events = []
    ctx = SkillContext("test", rig, events.append, None)
    start, observer, cloud = _beside_the_large_can(rig, ctx, gap_m=0.015)
    can = observer.read().obj_pose.copy()
    assert not observer.read().in_contact.any()
    assert close_in(rig, ctx, observer, cloud, sk.config)
    moved = rig.arm.read_state().wrist_pose.position - start
    assert 0.01 < moved[0] <= 0.03 + 0.003 and abs(moved[1]) < 0.005 and abs(moved[2]) < 0.005  # towards it
    shift = np.linalg.norm(observer.read().obj_pose[:2] - can[:2])
    assert 0.006 <= shift < 0.01  # touched, not shoved (guarded_stop_moved_m, above the tracker's noise)
    assert any("outside the sensor's gel" in str(e.data.get("message", "")) for e in events)
    tips = {int(g) for g in world.tip_geom_ids}
    assert any(c.geom1 in tips or c.geom2 in tips for c in world.contacts())  # it does touch


def test_without_the_motion_stop_a_contact_the_sensor_cannot_see_shoves_the_object(sim):
    from dataclasses import replace

    from skills.base import SkillContext

    world, rig = sim
    sk = get_skill("move_object_to_pose", contact=object(), force=object(), policy=object())
    sk.config = replace(sk.config, guarded_stop_moved_m=float("inf"))
    ctx = SkillContext("test", rig, lambda e: None, None)
    _, observer, cloud = _beside_the_large_can(rig, ctx, gap_m=0.015)
    can = observer.read().obj_pose.copy()
    assert not close_in(rig, ctx, observer, cloud, sk.config)  # it never feels the can
    assert np.linalg.norm(observer.read().obj_pose[:2] - can[:2]) > 0.005


def test_the_guarded_approach_gives_up_after_its_distance(sim):
    from skills.base import SkillContext

    world, rig = sim
    sk = get_skill("move_object_to_pose", contact=object(), force=object(), policy=object(),
                   guarded_approach_m=0.02)
    ctx = SkillContext("test", rig, lambda e: None, None)
    start, observer, cloud = _beside_the_large_can(rig, ctx, gap_m=0.06)
    assert not close_in(rig, ctx, observer, cloud, sk.config)
    assert not observer.read().in_contact.any()
    moved = rig.arm.read_state().wrist_pose.position - start
    assert 0.015 < moved[0] < 0.02 + 0.003  # went the whole 2 cm, no farther


def test_the_neighbour_cloud_covers_the_other_objects_at_their_tracked_poses(sim):
    from skills.perception_source import neighbour_cloud

    world, rig = sim
    pts = neighbour_cloud(rig, "large can", points_per_object=50)
    others = [o for o in rig.scene.objects if o.name != "large can"]
    assert pts.shape == (50 * len(others), 3) and np.all(pts[:, 2] >= -1e-6)
    frame = rig.tracker.read()
    can = frame["large can"].pose2d
    assert np.linalg.norm(pts[:, :2] - [can.x, can.y], axis=1).min() > 0.05  # nothing on the can itself
    for o in others:  # every neighbour has points within its own extent of its tracked position
        p = frame[o.name].pose2d
        assert np.linalg.norm(pts[:, :2] - [p.x, p.y], axis=1).min() < 0.05, o.name


def test_with_a_neighbour_clearance_a_candidate_clear_of_the_neighbours_is_preferred(sim):
    from hardware.scene.polygon import near_polyline

    world, rig = sim
    sk = get_skill("move_object_to_pose", contact=object(), force=object(), policy=object(),
                   neighbour_clearance_m=0.01)
    row = lambda x: np.concatenate([POSTURE, mat_to_rot6d(DOWN), [x, 0.0, 0.30]])  # noqa: E731
    near, far = row(0.0), row(0.1)
    # a neighbour's points 5 mm beside the fingertips of the first candidate
    hc = HandClearance()
    hc.hand.forward(_qpos(np.array([0.0, 0.0, 0.30])))
    neighbour = hc.hand.tips()[1] + np.array([-0.02, 0.0, 0.0])
    pen = hc.penetration(_qpos(np.array([0.0, 0.0, 0.30])), neighbour[None], margin_m=0.01)
    assert pen.links_m == 0.0 and 0.0 < pen.tips_m < 0.01  # within the margin, not inside
    _, pose = _pick(sk, rig, np.stack([near, far]), None, neighbour[None])
    assert abs(pose.position[0] - 0.1) < 1e-9  # the one that keeps clear
    _, pose = _pick(sk, rig, np.stack([near]), None, neighbour[None])
    assert abs(pose.position[0]) < 1e-9  # no clear one: the neighbour does not veto the only one
    default = get_skill("move_object_to_pose", contact=object(), force=object(), policy=object())
    _, pose = _pick(default, rig, np.stack([near, far]), None, neighbour[None])
    assert abs(pose.position[0] - 0.1) < 1e-9  # the default keeps 1 cm clear too
    off = get_skill("move_object_to_pose", contact=object(), force=object(), policy=object(),
                    neighbour_clearance_m=None)
    _, pose = _pick(off, rig, np.stack([near, far]), None, neighbour[None])
    assert abs(pose.position[0]) < 1e-9  # neighbours ignored: the first of two equally typical ones
    pts = np.array([[0.0, 0.1], [0.5, 0.05], [0.5, 0.3], [-0.2, 0.0]])
    np.testing.assert_array_equal(near_polyline(pts, np.array([[0.0, 0.0], [1.0, 0.0]]), 0.15),
                                  [True, True, False, False])


def test_a_candidate_the_push_guard_lets_start_comes_next_and_crowding_names_the_neighbour(sim):
    """No candidate keeps the 1 cm neighbour clearance: the one the push guard (3 mm, 2.5 cm from the part of
    a neighbour that could tip) lets start is chosen; ``crowding`` names the neighbours whose fragile part
    the hand comes within 3 mm of."""
    from skills.dexmove.candidates import crowding
    from skills.perception_source import Neighbours

    world, rig = sim
    sk = get_skill("move_object_to_pose", contact=object(), force=object(), policy=object())
    row = lambda x: np.concatenate([POSTURE, mat_to_rot6d(DOWN), [x, 0.0, 0.30]])  # noqa: E731
    hc = HandClearance()
    hc.hand.forward(_qpos(np.array([0.0, 0.0, 0.30])))
    tip = hc.hand.tips()[1]
    # beside the first candidate's fingertip, within 1 cm but beyond 3 mm; beside the second's, within 3 mm
    roomy = tip + np.array([-0.02, 0.0, 0.0])
    tight = tip + np.array([0.1 - 0.0135, 0.0, 0.0])
    for pt, x, gap_lo, gap_hi in ((roomy, 0.0, 0.003, 0.01), (tight, 0.1, 0.0, 0.003)):
        pen = hc.penetration(_qpos(np.array([x, 0.0, 0.30])), pt[None], margin_m=0.01)
        assert 0.01 - gap_hi < pen.tips_m < 0.01 - gap_lo and pen.links_m == 0.0  # the gap to the fingertip
    pts = np.stack([roomy, tight]).astype(np.float32)
    flat = Neighbours(pts, np.zeros(2, bool), np.array([0, 1]), ("book", "mouse"))
    c = pick_contact(rig, np.stack([row(0.1), row(0.0)]), sk.config, None, flat.points, fragile=flat.fragile)
    assert abs(c.wrist_pos[0]) < 1e-9  # the guard lets it start: roomy's 3 mm is kept
    other = pick_contact(rig, np.stack([row(0.1)]), sk.config, None, flat.points, fragile=flat.fragile)
    assert crowding(c, flat, sk.config) == () and crowding(other, flat, sk.config) == ()  # nothing can tip
    cans = Neighbours(pts, np.ones(2, bool), np.array([0, 1]), ("can", "bottle"))
    c = pick_contact(rig, np.stack([row(0.1), row(0.0)]), sk.config, None, cans.points, fragile=cans.fragile)
    assert abs(c.wrist_pos[0]) < 1e-9  # neither keeps 2.5 cm: the one not within 3 mm of a can's top
    assert crowding(c, cans, sk.config) == ()
    assert crowding(other, cans, sk.config) == ("bottle",)
    assert crowding(other, Neighbours(pts, np.ones(2, bool)), sk.config) == ("a neighbour",)
    off = get_skill("move_object_to_pose", contact=object(), force=object(), policy=object(),
                    push_neighbour_clearance_m=None)
    assert crowding(other, cans, off.config) == ()  # no guard: never crowded


def test_the_descent_past_a_cans_top_crowds_the_hand(sim):
    """The hand comes down vertically onto its contact pose: a fingertip that ends 4 cm under a can's fragile
    top point and 1.4 cm beside it (2 mm from its surface: pressing on the harmless lower half) passed that
    point on the way. ``swept_down`` repeats each fragile point every 1 cm down to the table, so the contact is
    ``crowded``; the plain points are not (the finger above the tip keeps clear of the point)."""
    from skills.dexmove.candidates import crowding
    from skills.perception_source import Neighbours

    _, rig = sim
    sk = get_skill("move_object_to_pose", contact=object(), force=object(), policy=object())
    row = np.concatenate([POSTURE, mat_to_rot6d(DOWN), [0.0, 0.0, 0.30]])
    hc = HandClearance()
    hc.hand.forward(_qpos(np.array([0.0, 0.0, 0.30])))
    top = hc.hand.tips()[1] + np.array([0.014, 0.0, 0.04])
    pts = np.stack([top, top - [0.0, 0.0, 0.04]]).astype(np.float32)  # a fragile top point, a low one
    can = Neighbours(pts, np.array([True, False]), np.array([0, 0]), ("can",))
    swept = can.swept_down()
    n = int(np.floor(top[2] / 0.01))
    assert len(swept.points) == 2 + n and swept.fragile[2:].all() and (swept.owner == 0).all()
    np.testing.assert_allclose(swept.points[2:, 2], top[2] - 0.01 * np.arange(1, n + 1), atol=1e-6)
    np.testing.assert_allclose(swept.points[2:, :2], np.repeat(top[None, :2], n, axis=0), atol=1e-6)
    c = pick_contact(rig, row[None], sk.config, None, swept.points, fragile=swept.fragile)
    assert crowding(c, can, sk.config) == ()  # at the contact pose the top point is 4 cm above the tip
    assert crowding(c, swept, sk.config) == ("can",)  # ... but the tip came down through it
    low = Neighbours(pts, np.zeros(2, bool), np.array([0, 0]), ("can",))
    assert low.swept_down() is low  # nothing fragile: nothing to sweep


def test_an_aborted_move_holds_the_wrist_where_it_is(sim):
    from hardware.geometry import Pose3D
    from skills.base import SkillContext
    from skills.motion import move_wrist

    world, rig = sim
    ctx = SkillContext("test", rig, lambda e: None, None)
    start = rig.arm.read_state().wrist_pose
    calls = []
    far = Pose3D(start.position + np.array([0.3, 0.0, 0.0]), start.quat)
    assert not move_wrist(rig, ctx, far, timeout_s=5.0, abort=lambda: calls.append(1) or len(calls) >= 6)
    stopped = rig.arm.read_state().wrist_pose.position.copy()
    assert 0.005 < stopped[0] - start.position[0] < 0.15  # on its way, far from the target
    for _ in range(30):
        rig.clock.sleep(1 / 30)
    assert np.linalg.norm(rig.arm.read_state().wrist_pose.position - stopped) < 0.03  # and it stays


def test_a_yaw_free_goal_is_measured_at_the_objects_own_yaw():
    from hardware.geometry import Pose2D
    from skills import MoveGoal

    target = Pose2D(0.1, 0.0, 0.5)
    final = Pose2D(0.1, 0.0, 1.2)
    assert MoveGoal.at("book", target).errors(final) == (0.0, pytest.approx(0.7))
    assert MoveGoal.at("book", target, yaw_free=True).errors(final) == (0.0, 0.0)


def test_on_the_fr3_candidates_the_arm_can_reach_and_reachable_push_ends_come_first():
    from hardware.geometry import Pose2D
    from hardware.sim import SimRigSettings, build_sim_rig

    sk = get_skill("move_object_to_pose", contact=object(), force=object(), policy=object())
    row = lambda x: np.concatenate([POSTURE, mat_to_rot6d(DOWN), [x, 0.0, 0.30]])  # noqa: E731
    beyond, near, nearer = row(0.40), row(-0.10), row(-0.30)  # the FR3 stands at x = -0.7: 0.40 is out of reach
    _, floating = build_sim_rig(SimRigSettings(perception="model"))
    _, arm = build_sim_rig(SimRigSettings(perception="model", arm="fr3"))
    with floating, arm:
        assert abs(_pick(sk, floating, np.stack([beyond, near]))[1].position[0] - 0.40) < 1e-9  # the first: anywhere
        assert abs(_pick(sk, arm, np.stack([beyond, near]))[1].position[0] + 0.10) < 1e-9
        assert abs(_pick(sk, arm, np.stack([beyond]))[1].position[0] - 0.40) < 1e-9  # nothing better: tried clamped
        # a 35 cm push away from the robot: carried along, -0.10 ends at 0.25 (out of reach), -0.30 at 0.05
        carry = (Pose2D(-0.2, 0.0, 0.0), Pose2D(0.15, 0.0, 0.0))
        for order in ([near, nearer], [nearer, near]):
            assert abs(pick_contact(arm, np.stack(order), sk.config, carry=carry).wrist_pos[0] + 0.30) < 1e-9
        back = (Pose2D(-0.2, 0.0, 0.0), Pose2D(-0.3, 0.0, 0.0))  # both stay in reach: the plain choice stands
        plain = pick_contact(arm, np.stack([near, nearer]), sk.config).wrist_pos[0]
        assert pick_contact(arm, np.stack([near, nearer]), sk.config, carry=back).wrist_pos[0] == plain


def test_move_wrist_waits_for_the_pose_the_arm_applied_not_the_one_asked():
    from hardware.sim import SimRigSettings, build_sim_rig
    from skills.base import SkillContext
    from skills.motion import move_wrist

    _, rig = build_sim_rig(SimRigSettings(perception="model", arm="fr3"))
    with rig:
        home = rig.arm.read_state().wrist_pose
        far = type(home)(np.array([0.45, 0.0, 0.25]), home.quat)
        t0 = rig.clock.now()
        assert move_wrist(rig, SkillContext("test", rig, None, None), far, timeout_s=8.0, tol_m=0.01)  # the clamp
        assert rig.clock.now() - t0 < 6.0 and rig.arm.reach.clamps == 1


def test_the_transit_height_is_lowered_to_what_the_arm_can_hold():
    from types import SimpleNamespace

    from hardware.geometry import Pose3D
    from skills.dexmove.contact import _held_height

    quat = mat_to_quat(DOWN)
    ceiling = {"z": 0.27}

    def reachable(pose):  # an arm at the edge of its reach: it cannot hold the hand higher than the ceiling
        return pose.position[2] <= ceiling["z"] + 1e-9

    rig = SimpleNamespace(arm=SimpleNamespace(reachable=reachable))
    poses = (Pose3D(np.array([0.1, 0.0, 0.2]), quat), Pose3D(np.array([0.3, 0.1, 0.15]), quat))
    z = _held_height(rig, poses, 0.40, 0.15)
    assert 0.27 - (0.40 - 0.15) / 32 <= z <= 0.27  # within one halving below the ceiling, never above it
    ceiling["z"] = 1.0
    assert _held_height(rig, poses, 0.40, 0.15) == 0.40  # an arm that reaches: the asked height itself

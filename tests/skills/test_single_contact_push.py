"""The single-contact pushing baseline: geometry helpers, pushes in sim, and its failure paths."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hardware import allegro
from hardware.errors import ConfigError
from hardware.geometry import Pose3D
from hardware.scene import load_default_scene
from hardware.scene.polygon import (
    clamp_to_face,
    footprint_contacts,
    pick_face,
    polygon_centroid,
    ray_exit_distance,
    rectangle,
)
from hardware.sim import SimRigSettings, SimWorld, WorldConfig, build_sim_rig
from skills import MoveGoal, get_skill
from skills.single_contact_push import (
    INDEX_TIP_IN_WRIST_M,
    POKE_POSTURE_RAD,
    SingleContactPush,
    SingleContactPushConfig,
)


def test_index_tip_offset_matches_the_hand_model():
    w = SimWorld(load_default_scene(), WorldConfig(home_hand_rad=tuple(POKE_POSTURE_RAD)))
    w.teleport_wrist(Pose3D(np.array([0.0, 0.0, 0.5]), allegro.FINGERS_DOWN_QUAT))
    w.advance(0.5)
    wrist = w.wrist_pose()
    tip_in_wrist = wrist.rotation.T @ (w.tip_positions()[0] - wrist.position)
    assert np.allclose(tip_in_wrist, INDEX_TIP_IN_WRIST_M, atol=0.002)
    others = w.tip_positions()[1:, 2]
    assert np.all(others > w.tip_positions()[0, 2] + 0.12)  # the other fingertips are curled well above


def test_footprint_geometry_on_a_rectangle():
    box = rectangle((0.0, 0.0), (0.2, 0.1))
    assert ray_exit_distance(box, np.zeros(2), np.array([1.0, 0.0])) == pytest.approx(0.1)
    assert ray_exit_distance(box, np.zeros(2), np.array([0.0, -1.0])) == pytest.approx(0.05)
    d = np.array([1.0, 1.0]) / math.sqrt(2)
    assert ray_exit_distance(box, np.zeros(2), d) == pytest.approx(0.05 * math.sqrt(2))
    assert np.allclose(polygon_centroid(box + [0.3, -0.1]), [0.3, -0.1])
    pts, normals = footprint_contacts(box)
    assert len(pts) > 20
    # every candidate lies on the boundary and its normal is the face's axis-aligned outward normal
    on_x_face = np.isclose(np.abs(pts[:, 0]), 0.1)
    on_y_face = np.isclose(np.abs(pts[:, 1]), 0.05)
    assert np.all(on_x_face | on_y_face)
    assert np.allclose(normals[on_x_face], np.sign(pts[on_x_face, 0])[:, None] * [1.0, 0.0], atol=1e-6)
    assert np.allclose(normals[on_y_face], np.sign(pts[on_y_face, 1])[:, None] * [0.0, 1.0], atol=1e-6)
    # the faces' contacts run to 6 mm from the corners (the longest levers) and are at most 1 cm apart
    assert np.isclose(np.abs(pts[on_x_face, 1]).max(), 0.05 - 0.006)
    assert np.isclose(np.abs(pts[on_y_face, 0]).max(), 0.1 - 0.006)
    top = np.sort(pts[on_y_face & (pts[:, 1] > 0), 0])
    assert np.all(np.diff(top) <= 0.01 + 1e-9) and len(top) == 20
    can = np.array([[math.cos(a), math.sin(a)] for a in np.linspace(0, 2 * math.pi, 64, endpoint=False)]) * 0.05
    pts, normals = footprint_contacts(can)  # a curve: every 1 cm, the smoothed normals point outwards
    assert len(pts) == int(2 * math.pi * 0.05 / 0.01) and np.all(np.einsum("ij,ij->i", normals, pts / 0.05) > 0.99)


def test_translation_faces_and_push_cone():
    box = rectangle((0.0, 0.0), (0.44, 0.135))  # a keyboard's outline, CCW from (-x, -y)
    along = np.array([-math.cos(0.6), -math.sin(0.6)])  # 34 deg off the -x axis
    face = pick_face(box, along, 0.03)
    p0, p1 = box[face], box[(face + 1) % 4]
    assert np.allclose(p0[0], 0.22) and np.allclose(p1[0], 0.22)  # the +x short end, pushed towards -x
    # the centroid ray leaves through the long side; the push direction is clamped to its normal's cone
    u = clamp_to_face(box, np.zeros(2), along, 0.35)
    assert math.degrees(math.acos(float(u @ np.array([0.0, -1.0])))) == pytest.approx(20.05, abs=0.1)
    assert pick_face(np.array([[math.cos(a), math.sin(a)] for a in np.linspace(0, 2 * math.pi, 64, endpoint=False)])
                     * 0.05, along, 0.03) is None  # a can has no face
    # a small rock (random desk 8) whose only 3 cm edge faces +y: pushed towards -y that face would be
    # 140 deg off the way (the pusher pushed it 45 s without moving it); its outline counts as round there
    rock = np.array([[-0.02316, 0.003375], [-0.019831, -0.012887], [-0.014511, -0.016027], [0.005536, -0.020409],
                     [0.021951, -0.00576], [0.022606, 0.00003], [0.02316, 0.020409], [-0.010222, 0.018131]])
    assert pick_face(rock, np.array([0.0, -1.0]), 0.03) == 6  # inward normal -y: pushed from +y, flat on
    towards = np.array([math.cos(math.radians(40)), math.sin(math.radians(40))])
    assert pick_face(rock, towards, 0.03) is None
    assert pick_face(box, towards, 0.03) is not None  # a box always has a face within 45 deg


def _run(goal_fn, **options):
    world, rig = build_sim_rig(SimRigSettings(perception="model"))
    events = []
    with rig:
        start = rig.tracker.read()
        goal = goal_fn(start)
        res = get_skill("single_contact_push", **options).run(rig, goal, events=events.append)
    return world, rig, res, events


def test_pushes_the_book_to_a_translated_target():
    world, rig, res, events = _run(lambda f: MoveGoal(object="book", x=f["book"].pose2d.x + 0.12,
                                                      y=f["book"].pose2d.y + 0.03, yaw=0.0))
    assert res.success, res
    assert res.metrics["pos_err_m"] <= 0.012 + 1e-9 and res.metrics["yaw_err_deg"] <= 3.0
    phases = [e.data["phase"] for e in events if e.kind == "phase"]
    assert phases[0] == "perceive" and phases[1] == "contact" and "push" in phases and phases[-1] == "verify"
    steps = [e for e in events if e.kind == "step"]
    assert steps and all("contact" in e.data for e in steps)
    assert 0 < res.metrics["contact_time_s"] <= res.metrics["time_s"] < res.duration_s
    assert res.metrics["self_collision"] is False and res.metrics["retries"] >= 0
    assert not world.self_collisions()


def test_rotates_the_book_towards_its_target_yaw():
    world, rig, res, _ = _run(lambda f: MoveGoal(object="book", x=f["book"].pose2d.x + 0.10,
                                                 y=f["book"].pose2d.y + 0.08, yaw=math.radians(35)),
                              timeout_s=25.0)
    final_yaw = world.object_pose("book").yaw
    assert abs(final_yaw - math.radians(35)) < math.radians(10), (math.degrees(final_yaw), res)
    assert res.metrics["strokes"] >= 2  # a rotation stroke and translation strokes


def test_bad_goals_are_rejected_before_motion():
    world, rig = build_sim_rig(SimRigSettings(perception="model"))
    skill = SingleContactPush()
    with rig:
        with pytest.raises(ConfigError, match="unknown object 'teapot'"):
            skill.run(rig, MoveGoal(object="teapot", x=0.0, y=0.0))
        with pytest.raises(ConfigError, match="off the table"):
            skill.run(rig, MoveGoal(object="book", x=0.0, y=0.39))
    assert world.time == 0.0


def test_stale_tracker_stops_the_skill():
    world, rig = build_sim_rig(SimRigSettings(perception="model"))

    def stall_on_push(e):
        if e.kind == "phase" and e.data["phase"] == "push":
            rig.tracker.stall(2.0)

    with rig:
        p = rig.tracker.read()["book"].pose2d
        res = SingleContactPush().run(rig, MoveGoal(object="book", x=p.x + 0.2, y=p.y), events=stall_on_push)
        assert not res.success and res.status == "failed"
        assert "StaleSensorError" in res.message
        assert rig.arm.stopped and rig.hand.stopped


def test_object_lost_mid_push_stops_the_skill():
    """A tracker gone blind mid-push: the stroke ends, the hand backs off, lifts and moves aside to look
    again (a hand can hide a marker), and the run stops when it still sees nothing."""
    from hardware.sim import TrackerNoiseConfig

    world, rig = build_sim_rig(SimRigSettings(perception="model", tracker="exact"))

    def blind_on_push(e):
        if e.kind == "phase" and e.data["phase"] == "push":
            rig.tracker.config = TrackerNoiseConfig(dropout_prob=1.0)

    with rig:
        p = rig.tracker.read()["book"].pose2d
        res = SingleContactPush().run(rig, MoveGoal(object="book", x=p.x + 0.2, y=p.y), events=blind_on_push)
    assert not res.success and "cannot see 'book' with the hand lifted and moved aside" in res.message
    assert res.duration_s < 12.0  # approach, back off, two lost-object timeouts and the move aside: not the time-out


def test_a_stroke_goes_on_dead_reckoned_while_the_hand_hides_the_object():
    """The tracker blind for 0.8 s from the first touch (a hand hiding the markers): the stroke goes on with
    the pose moving with the wrist (under ``lost_contact_s``), the object keeps moving, and the run succeeds."""
    from hardware.sim import TrackerNoiseConfig

    world, rig = build_sim_rig(SimRigSettings(perception="model", tracker="exact"))
    blind: dict[str, float] = {}

    def blind_on_touch(e):
        if e.kind == "step" and e.data.get("contact") and "from_s" not in blind:
            blind["from_s"], blind["x0"] = world.time, world.object_pose("book").position[0]
            rig.tracker.config = TrackerNoiseConfig(dropout_prob=1.0)
        elif "from_s" in blind and "x1" not in blind and world.time >= blind["from_s"] + 0.8:
            blind["x1"] = world.object_pose("book").position[0]
            rig.tracker.config = TrackerNoiseConfig()

    with rig:
        p = rig.tracker.read()["book"].pose2d
        res = SingleContactPush().run(rig, MoveGoal(object="book", x=p.x + 0.15, y=p.y), events=blind_on_touch)
    assert "x1" in blind and blind["x1"] - blind["x0"] > 0.03  # pushed on, blind
    assert res.success, res


def test_invisible_object_fails_without_moving():
    world, rig = build_sim_rig(SimRigSettings(perception="model", tracker_dropout_prob=1.0))
    with rig:
        before = world.commanded_wrist_pose().position.copy()
        res = SingleContactPush().run(rig, MoveGoal(object="book", x=0.0, y=-0.2))
    assert not res.success and "cannot see 'book'" in res.message
    assert np.allclose(world.commanded_wrist_pose().position, before)


def test_an_object_already_toppled_fails_without_moving_or_raising():
    world, rig = build_sim_rig(SimRigSettings(perception="model"))
    with rig:
        p = world.object_pose("large can").position
        half = math.sqrt(0.5)  # lying on its side
        world.set_object_pose("large can", Pose3D(np.array([p[0], p[1], 0.05]), np.array([half, half, 0.0, 0.0])))
        before = world.commanded_wrist_pose().position.copy()
        res = SingleContactPush().run(rig, MoveGoal(object="large can", x=p[0] + 0.05, y=p[1]))
    assert not res.success and "toppled" in res.message
    assert np.allclose(world.commanded_wrist_pose().position, before)


def test_the_hand_does_not_come_down_on_a_neighbour_that_could_tip(monkeypatch):
    """The fragile part of a (made-up) neighbour fills the air 6-16 cm above the table all around the book,
    where the curled fingers' knuckles would go: no stroke has room, the run ends ``crowded`` before the hand
    comes down and the book stays where it was. A flat neighbour's points there do not stop it."""
    import skills.single_contact_push.skill as pusher
    from skills import CROWDED_REASON
    from skills.perception_source import Neighbours

    world, rig = build_sim_rig(SimRigSettings(perception="model"))
    book = world.object_pose("book").position
    g = np.linspace(-0.25, 0.25, 26)
    xx, yy, zz = np.meshgrid(g, g, np.linspace(0.06, 0.16, 6))
    air = np.column_stack([xx.ravel() + book[0], yy.ravel() + book[1], zz.ravel()]).astype(np.float32)
    far = np.linalg.norm(air[:, :2] - book[:2], axis=1) > 0.08  # not in the book's own space
    for fragile, crowded in ((True, True), (False, False)):
        around = Neighbours(air[far], np.full(int(far.sum()), fragile), np.zeros(int(far.sum()), int), ("vase",))
        monkeypatch.setattr(pusher, "neighbours", lambda rig, name, seed=0, points_per_object=200, a=around: a)
        with rig:
            res = SingleContactPush(timeout_s=4.0).run(rig, MoveGoal(object="book", x=book[0] + 0.1, y=book[1]))
            moved = np.linalg.norm(world.object_pose("book").position[:2] - book[:2])
        assert (res.metrics["reason"] == CROWDED_REASON) is crowded, res.message
        if crowded:
            assert not res.success and "vase" in res.message and moved < 0.002
        else:
            assert moved > 0.01  # pushed


def test_time_out_returns_a_failed_result():
    _, _, res, _ = _run(lambda f: MoveGoal(object="book", x=f["book"].pose2d.x + 0.3, y=f["book"].pose2d.y),
                        timeout_s=2.0)
    assert not res.success and "timed out after 2 s" in res.message
    assert res.duration_s < 3.0


def test_config_is_validated():
    with pytest.raises(ConfigError, match="unknown option.*'pushspeed'.*push_speed_m_s"):
        SingleContactPush(pushspeed=0.1)
    with pytest.raises(ConfigError, match="push_speed_m_s must be a positive number"):
        SingleContactPushConfig(push_speed_m_s=-1.0)
    with pytest.raises(ConfigError, match="tip_height_m"):
        SingleContactPushConfig(tip_height_m=0.005)

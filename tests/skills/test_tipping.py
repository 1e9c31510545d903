"""The quasi-static tipping test: where a stack of bricks tips under a sliding push, and the pusher's
stroke planner turning away from such pushes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hardware.geometry import Pose2D
from hardware.scene.polygon import polygon_centroid
from hardware.scene.schema import BoxObject, CompoundObject, CylinderObject
from skills import MoveGoal
from skills.single_contact_push import SingleContactPushConfig
from skills.single_contact_push.planner import StrokePlanner
from skills.tipping import TipModel

# a bottom brick 3.2 cm deep along x (x in [-0.028, 0.004]), three more stacked over its +x edge
STACK = CompoundObject(name="stack", mass=0.05, pose=(0.0, 0.0, 0.0), parts=[
    {"size": (0.064, 0.032, 0.0192), "pos": (-0.012, 0.0, -0.0288), "yaw": 90.0},
    {"size": (0.032, 0.032, 0.0192), "pos": (0.004, 0.0, -0.0096), "yaw": 90.0},
    {"size": (0.048, 0.032, 0.0192), "pos": (0.004, 0.016, 0.0096), "yaw": 0.0},
    {"size": (0.032, 0.032, 0.0192), "pos": (0.004, 0.016, 0.0288), "yaw": 90.0},
])


def _u(deg: float) -> np.ndarray:
    return np.array([math.cos(math.radians(deg)), math.sin(math.radians(deg))])


def test_a_box_and_a_can_pushed_low_never_tip():
    for obj in (BoxObject(name="b", mass=0.3, size=(0.1, 0.05, 0.05), pose=(0, 0, 0)),
                CylinderObject(name="c", mass=0.2, size=(0.03, 0.12), pose=(0, 0, 0))):
        tip = TipModel(obj, 0.015)
        assert all(tip.margin_m(_u(a), 0.7) > 0.01 for a in range(0, 360, 15)), obj.name
    can = TipModel(CylinderObject(name="c", mass=0.2, size=(0.03, 0.12), pose=(0, 0, 0)), 0.015)
    assert can.tip_height_m(0.7) == pytest.approx(0.03 / 0.7, rel=0.02)  # its radius over the friction


def test_the_stack_tips_when_pushed_towards_its_near_edge_only():
    tip = TipModel(STACK, 0.015)
    com = tip.com  # volume-weighted: over the bottom brick's +x half
    assert -0.012 < com[0] < 0.004
    assert tip.margin_m(_u(0.0), 0.7) < 0.0  # towards +x: the bottom brick's edge is 6 mm from the centre of mass
    assert tip.contact_height(_u(0.0)) == pytest.approx(0.015)  # the bottom brick sticks out towards -x
    assert tip.contact_height(_u(180.0)) > 0.04  # from +x the finger meets the overhanging third brick first
    assert tip.margin_m(_u(180.0), 0.7) < 0.0  # ... high up: that tips it too
    assert tip.margin_m(_u(90.0), 0.7) > 0.005 and tip.margin_m(_u(120.0), 0.7) > 0.01  # along +y: upright
    assert tip.margin_m(_u(0.0), 0.0) == pytest.approx(0.004 - com[0])  # no friction: the edge distance
    assert tip.tip_height_m(0.7) < 0.015  # a push at the fingertip's height can tip it


def test_the_pusher_turns_a_translation_that_would_tip_the_stack():
    cfg = SingleContactPushConfig()
    pose = Pose2D(0.0, 0.0, 0.0)
    goal = MoveGoal(object="stack", x=0.1, y=0.05, yaw=0.0)  # mostly along +x: the tipping direction
    planner = StrokePlanner(cfg, goal, STACK)
    stroke = planner.translation(STACK, pose, goal.pose)
    u = _u(math.degrees(stroke.heading))
    assert not planner.tips(pose, u) and u @ _u(math.degrees(math.atan2(0.05, 0.1))) > math.cos(cfg.tip_max_turn_rad)
    blind = StrokePlanner(cfg, goal)  # without the object's shape: straight at the target
    straight = blind.translation(STACK, pose, goal.pose)
    assert TipModel(STACK, cfg.tip_height_m).margin_m(_u(math.degrees(straight.heading)), cfg.tip_friction) < 0
    # straight along -y: every face within reach tips it, so there is no upright stroke
    assert planner.translation(STACK, pose, Pose2D(0.0, -0.1, 0.0), upright_only=True) is None
    assert planner.translation(STACK, pose, Pose2D(0.0, -0.1, 0.0)) is not None  # best effort without the flag


def test_the_pusher_turns_a_stroke_that_leaves_the_hand_no_room():
    """The room test (the skill's: the hand clear of neighbours that could tip) rules strokes out like the
    tipping test: a translation turns to the nearest direction with room, a rotation takes another contact;
    with room nowhere there is no upright stroke and the best effort is the plain one."""
    cfg = SingleContactPushConfig()
    box = BoxObject(name="box", mass=0.3, size=(0.1, 0.06, 0.05), pose=(0, 0, 0))
    pose, goal = Pose2D(0.0, 0.0, 0.0), MoveGoal(object="box", x=0.2, y=0.0, yaw=0.0)
    asked: list[tuple[np.ndarray, float]] = []

    def room(contact, u, travel_m):  # a can stands in the way of pushes within 30 deg of +x
        asked.append((np.asarray(contact), travel_m))
        return float(u @ _u(0.0)) < math.cos(math.radians(30.0))

    planner = StrokePlanner(cfg, goal, box, room=room)
    u = _u(math.degrees(planner.translation(box, pose, goal.pose).heading))
    # the nearest with room: the +x face's cone reaches 20 deg, so the side face's edge of its cone (70 deg)
    assert u @ _u(0.0) == pytest.approx(math.cos(math.pi / 2 - cfg.push_cone_rad), abs=1e-6)
    assert asked[0][1] == pytest.approx(0.2)  # the room is asked for the whole way to the target
    assert np.linalg.norm(asked[0][0] - [-0.05, 0.0]) < 1e-9  # at the pushed face, through the centre
    nowhere = StrokePlanner(cfg, goal, box, room=lambda c, u, t: False)
    assert nowhere.translation(box, pose, goal.pose, upright_only=True) is None
    assert nowhere.translation(box, pose, goal.pose).heading == pytest.approx(0.0)  # best effort: straight
    assert nowhere.rotation(box, pose, goal.pose, math.radians(40.0)) is None
    turn = MoveGoal(object="box", x=0.0, y=0.0, yaw=math.radians(40.0))  # at its place, to be turned
    assert StrokePlanner(cfg, turn, box, room=lambda c, u, t: False).turn_blocked(box, pose, math.radians(4.0))
    assert not StrokePlanner(cfg, turn, box).turn_blocked(box, pose, math.radians(4.0))
    assert not StrokePlanner(cfg, turn, box, room=lambda c, u, t: False).turn_blocked(box, pose, math.radians(80.0))
    free = StrokePlanner(cfg, goal, box)
    turn = free.rotation(box, pose, goal.pose, math.radians(40.0))
    blocked_at = turn.heading
    other = StrokePlanner(cfg, goal, box, room=lambda c, u, t: abs(math.atan2(u[1], u[0]) - blocked_at) > 0.1)
    assert abs(other.rotation(box, pose, goal.pose, math.radians(40.0)).heading - blocked_at) > 0.1
    can = CylinderObject(name="can", mass=0.2, size=(0.03, 0.12), pose=(0, 0, 0))
    round_planner = StrokePlanner(cfg, MoveGoal(object="can", x=0.2, y=0.0, yaw=0.0), can, room=room)
    u = _u(math.degrees(round_planner.translation(can, pose, Pose2D(0.2, 0.0, 0.0)).heading))
    assert math.cos(math.radians(30.0)) > u @ _u(0.0) > math.cos(cfg.tip_max_turn_rad)  # a round outline turns too


def test_a_push_off_the_centre_takes_less_force_and_tips_less():
    """The limit surface's ellipsoid: a push with lever l moves the object with 1 / sqrt(1 + (l / rho)^2) of
    the sliding force, rho the support area's mean distance from the centre of mass (a square's: 0.383 x its
    side); the tipping margin of a turning push is wider than that of a push through the centre."""
    square = TipModel(BoxObject(name="sq", mass=0.1, size=(0.04, 0.04, 0.03), pose=(0, 0, 0)), 0.015)
    assert square.pivot_radius_m == pytest.approx(0.3826 * 0.04, rel=0.02)
    assert square.push_fraction(0.0) == 1.0
    rho = square.pivot_radius_m
    assert square.push_fraction(rho) == pytest.approx(1 / math.sqrt(2))
    fractions = [square.push_fraction(lever) for lever in (0.0, 0.005, 0.01, 0.02, 0.04)]
    assert all(a > b for a, b in zip(fractions, fractions[1:], strict=False))
    tip = TipModel(STACK, 0.015)
    margins = [tip.margin_m(_u(0.0), 0.7, lever_m=lever) for lever in (0.0, 0.01, 0.02, 0.04)]
    assert all(a < b < tip.margin_m(_u(0.0), 0.0) for a, b in zip(margins, margins[1:], strict=False))
    assert margins[0] < 0.0 < margins[-1]  # towards the near edge: tips when slid, not when turned far off it


# bricks crossed at 90 deg: a 2 x 4 brick along y, a 2 x 2 on it, a 2 x 4 along x on top (random desk 100006)
CROSS = CompoundObject(name="cross", mass=0.05, pose=(0.0, 0.0, 0.0), parts=[
    {"size": (0.064, 0.032, 0.0192), "pos": (0.0, 0.0, -0.0192), "yaw": 90.0},
    {"size": (0.032, 0.032, 0.0192), "pos": (0.0, 0.016, 0.0), "yaw": 90.0},
    {"size": (0.064, 0.032, 0.0192), "pos": (0.0, 0.0, 0.0192), "yaw": 0.0},
])


def test_the_pusher_turns_crossed_bricks_at_a_corner_of_their_outline():
    """The contacts on a face run to 6 mm from its corners, where the lever is longest: the crossed stack's
    near-round outline (its faces 3.2 cm) has a lever of 1 cm there and is turned, both ways, by pushes that
    keep it upright; with only the mid-face contacts it had none."""
    cfg = SingleContactPushConfig()
    pose = Pose2D(0.0, 0.0, 0.0)
    for turn_deg in (60.0, -60.0):
        goal = MoveGoal(object="cross", x=0.0, y=0.0, yaw=math.radians(turn_deg))
        planner = StrokePlanner(cfg, goal, CROSS)
        assert planner.can_rotate(CROSS)
        stroke = planner.rotation(CROSS, pose, goal.pose, math.radians(turn_deg))
        assert stroke is not None and stroke.sign == math.copysign(1.0, turn_deg)
        c = planner.centre_local(CROSS)
        u = -stroke.normal_local
        lever = (stroke.contact_local[0] - c[0]) * u[1] - (stroke.contact_local[1] - c[1]) * u[0]
        assert stroke.sign * lever >= cfg.min_lever_m
        assert not planner._tips_local(u, abs(lever))


def test_the_pusher_pushes_a_stack_through_its_centre_of_mass_with_a_gentle_steer():
    """A translation's push line passes the centre of friction - the stack's centre of mass, over its bottom
    brick - not its outline's centroid; the goal is met when that centre reaches where the goal puts it; the
    yaw steering shifts the contact by at most 1.3 pivot radii per radian (a keyboard keeps 0.15 m/rad)."""
    cfg = SingleContactPushConfig()
    pose = Pose2D(0.1, -0.05, math.radians(30.0))
    goal = MoveGoal(object="stack", x=0.1, y=0.15, yaw=math.radians(30.0))
    planner = StrokePlanner(cfg, goal, STACK)
    tip = TipModel(STACK, cfg.tip_height_m)
    assert np.allclose(planner.centre_local(STACK), tip.com)
    assert np.linalg.norm(tip.com - polygon_centroid(STACK.local_footprint())) > 0.005  # they differ here
    c, aim = planner.centres(STACK, pose)
    assert np.allclose(aim - c, [0.0, 0.2])  # same yaw: the centre travels as the pose does
    stroke = planner.translation(STACK, pose, goal.pose)
    u = _u(math.degrees(stroke.heading))
    contact = planner.contact_point(STACK, pose, stroke, u)
    assert abs((contact - c)[0] * u[1] - (contact - c)[1] * u[0]) < 1e-9  # on the line through the centre
    assert planner.steer_m_per_rad() == pytest.approx(1.3 * tip.pivot_radius_m) and planner.steer_m_per_rad() < 0.03
    keyboard = BoxObject(name="kb", mass=0.6, size=(0.44, 0.135, 0.03), pose=(0, 0, 0))
    assert StrokePlanner(cfg, goal, keyboard).steer_m_per_rad() == cfg.yaw_steer_m_per_rad
    assert StrokePlanner(cfg, goal).steer_m_per_rad() == cfg.yaw_steer_m_per_rad  # no shape: the plain gain

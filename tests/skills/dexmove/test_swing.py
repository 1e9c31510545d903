"""The swing detour: its geometry, the waypoint's hand-over to the target, and when the skill uses it."""

from __future__ import annotations

import math

import pytest

from dexmove_app.rig import load_scene_arg
from hardware.geometry import Pose2D
from hardware.sim import SimRigSettings, build_sim_rig
from skills import MoveGoal, get_skill
from skills.dexmove.state import RunState
from skills.dexmove.swing import plan_swing, swing_waypoints
from skills.observation import Observer


def _dist(a: Pose2D, b: Pose2D) -> float:
    return math.hypot(a.x - b.x, a.y - b.y)


def test_both_legs_have_the_leg_length_and_the_waypoint_carries_half_the_turn():
    start, target = Pose2D(0.0, 0.0, 0.2), Pose2D(0.06, 0.0, 1.2)
    ws = swing_waypoints(start, target, 0.15, toward=(0.0, -1.0))
    assert len(ws) == 2
    for w in ws:
        assert _dist(w, start) == pytest.approx(0.15) and _dist(w, target) == pytest.approx(0.15)
        assert w.yaw == pytest.approx(0.7)
    assert ws[0].y < 0 < ws[1].y  # the side nearer ``toward`` first


def test_the_half_turn_is_taken_the_short_way_round():
    w = swing_waypoints(Pose2D(0.0, 0.0, 3.0), Pose2D(0.0, 0.05, -3.0), 0.15)[0]
    assert abs(w.yaw) == pytest.approx(math.pi, abs=1e-9)  # halfway through the 0.28 rad turn across +-pi


def test_an_in_place_goal_swings_towards_the_hint_and_a_far_goal_does_not_swing():
    start = Pose2D(0.2, 0.0, 0.0)
    ws = swing_waypoints(start, Pose2D(0.2, 0.0, 1.0), 0.15, toward=(0.0, 0.0))
    assert ws[0].x == pytest.approx(0.05) and ws[0].y == pytest.approx(0.0)
    assert swing_waypoints(start, Pose2D(0.5, 0.0, 1.0), 0.15) == []
    assert swing_waypoints(start, Pose2D(0.2, 0.0, 1.0), 0.0) == []


def test_the_networks_are_steered_to_the_waypoint_until_it_is_reached_then_to_the_target():
    target, way = Pose2D(0.1, 0.0, 1.0), Pose2D(0.0, 0.15, 0.5)
    run = RunState(Pose2D(0.0, 0.0, 0.0), MoveGoal.at("book", target), 0.0, waypoint=way)
    assert run.towards(Pose2D(0.0, 0.05, 0.1), 0.04) is way
    assert run.towards(Pose2D(0.01, 0.13, 0.4), 0.04) == target
    assert run.waypoint is None
    assert run.towards(Pose2D(0.0, 0.05, 0.1), 0.04) == target  # dropped for good


def _plan(scene, name, goal_xy_yaw, recording=False, **cfg):
    world, rig = build_sim_rig(SimRigSettings(perception="model"), scene=scene)
    with rig:
        sk = get_skill("move_object_to_pose", method="replan", **cfg)
        obs = Observer(rig, name).read()
        x, y, yaw = goal_xy_yaw(obs.obj_pose2d)
        goal = MoveGoal(object=name, x=x, y=y, yaw=yaw)
        return obs.obj_pose2d, plan_swing(rig, name, obs, goal, sk.config, recording=recording)


def test_a_long_object_turned_in_place_alone_on_the_table_swings():
    base = load_scene_arg("default")
    alone = base.model_copy(update={"objects": [base.object("keyboard")]})
    start, w = _plan(alone, "keyboard", lambda p: (p.x + 0.05, p.y, p.yaw + 1.2), swing_leg_m=0.15)
    assert w is not None
    assert _dist(w, start) == pytest.approx(0.15, abs=1e-6)
    assert w.yaw == pytest.approx(start.yaw + 0.6)


def test_no_swing_for_small_turns_short_objects_yaw_free_goals_or_a_crowded_table():
    base = load_scene_arg("default")
    alone = base.model_copy(update={"objects": [base.object("keyboard")]})
    assert _plan(alone, "keyboard", lambda p: (p.x + 0.05, p.y, p.yaw + 0.3))[1] is None  # small turn
    assert _plan(alone, "keyboard", lambda p: (p.x + 0.3, p.y, p.yaw + 1.2))[1] is None  # far enough already
    assert _plan(alone, "keyboard", lambda p: (p.x + 0.05, p.y, p.yaw + 1.2), swing_min_turn_rad=math.inf)[1] is None
    can = base.model_copy(update={"objects": [base.object("lego")]})
    assert _plan(can, "lego", lambda p: (p.x + 0.05, p.y, p.yaw + 1.2))[1] is None  # short object
    # the default desk: the mouse lies right beside the keyboard, inside any detour's sweep
    assert _plan(base, "keyboard", lambda p: (p.x + 0.05, p.y, p.yaw + 1.2))[1] is None


def test_a_recording_run_never_swings():
    """Rollout segments are labelled with the goal's target: a detour would mislabel them."""
    base = load_scene_arg("default")
    alone = base.model_copy(update={"objects": [base.object("keyboard")]})
    assert _plan(alone, "keyboard", lambda p: (p.x + 0.05, p.y, p.yaw + 1.2), recording=True)[1] is None


def test_a_yaw_free_goal_never_swings():
    base = load_scene_arg("default")
    alone = base.model_copy(update={"objects": [base.object("keyboard")]})
    world, rig = build_sim_rig(SimRigSettings(perception="model"), scene=alone)
    with rig:
        sk = get_skill("move_object_to_pose", method="replan")
        obs = Observer(rig, "keyboard").read()
        p = obs.obj_pose2d
        goal = MoveGoal(object="keyboard", x=p.x + 0.05, y=p.y, yaw=p.yaw + 1.2, yaw_free=True)
        assert plan_swing(rig, "keyboard", obs, goal, sk.config) is None

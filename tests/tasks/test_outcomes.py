"""Issue 23's failures, each a test: a blocked command clears the way, a toppled neighbour is reported and never
retried, a parked object left out of place fails the task, and the outcome lists every object.

The skill here is a test-only "teleport" that puts the object at its goal in the simulator (and, when told,
knocks a neighbour over or refuses a move), so the task layer's logic is tested without the cost and noise
of real pushes. The production code never sees the simulator: this skill lives in the test.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from hardware.geometry import Pose3D
from hardware.scene import load_scene_text
from hardware.scene.schema import CompoundObject
from hardware.sim import SimRigSettings, build_sim_rig
from skills import (
    CROWDED_REASON,
    MoveGoal,
    MoveSkill,
    SkillResult,
    get_skill,
    register_skill,
)
from skills.observation import SensorDataError
from tasks import ExecutorConfig, PlanningError, TaskExecutor, run_command
from tasks.planner import PlannerConfig

DESK = """\
name: corridor
table: {size: [1.0, 0.8]}
regions:
  - {name: region 1, center: [0.38, 0.0], size: [0.12, 0.12]}
objects:
  - {name: mug, shape: cylinder, size: [0.04, 0.1], mass: 0.2, pose: [-0.15, 0.0, 0]}
  - {name: bottle, shape: cylinder, size: [0.045, 0.12], mass: 0.2, pose: [0.1, 0.0, 0]}
  - {name: shelf, shape: box, size: [0.06, 0.3, 0.05], mass: 1.0, pose: [0.1, 0.25, 0]}
  - {name: tray, shape: box, size: [0.06, 0.3, 0.05], mass: 1.0, pose: [0.1, -0.25, 0]}
"""
"""The mug's way to region 1 passes the bottle, which stands in the only gap between shelf and tray."""

WORLD: dict = {}
"""The simulated world of the running test, for the test-only skill (set by the fixture)."""


@register_skill("test_outcomes_teleport")
class Teleport(MoveSkill):
    """Puts the object at its goal. ``WORLD['topple']`` = (mover, victim): moving ``mover`` tips ``victim`` over;
    ``WORLD['refuse']`` = (object, n): the object's n-th move and later ones fail without moving it;
    ``WORLD['blind']`` = object: moving it ends in a sensor failure (the skill base then stops the robot)."""

    def execute(self, rig, goal, ctx):
        world = WORLD["world"]
        counts = WORLD.setdefault("counts", {})
        counts[goal.object] = counts.get(goal.object, 0) + 1
        refuse = WORLD.get("refuse")
        if refuse and refuse[0] == goal.object and counts[goal.object] >= refuse[1]:
            return SkillResult(False, "slipped", metrics={"time_s": 0.1})
        crowd = WORLD.get("crowd")  # (object, neighbour): no room beside the neighbour while it stands at home
        if crowd and crowd[0] == goal.object and \
                world.object_pose(crowd[1]).to_pose2d().distance_to(world.scene.object(crowd[1]).pose2d) < 0.01:
            return SkillResult(False, "no room for the hand", metrics={"reason": CROWDED_REASON,
                                                                        "crowded_by": [crowd[1]]})
        if WORLD.get("blind") == goal.object:
            raise SensorDataError(f"the tracker cannot see {goal.object!r}, not even with the hand moved aside")
        ctx.phase("push")
        world.set_object_pose(goal.object, goal.pose)
        topple = WORLD.get("topple")
        if topple and topple[0] == goal.object:
            p = world.object_pose(topple[1]).position
            half = np.sqrt(0.5)  # 90 deg about x: lying on its side
            world.set_object_pose(topple[1], Pose3D(np.array([p[0] + 0.05, p[1], 0.05]), np.array([half, half, 0, 0])))
        rig.clock.sleep(0.1)
        return SkillResult(True, "teleported", metrics={"time_s": 0.1})


@pytest.fixture()
def desk():
    scene = load_scene_text(DESK)
    world, rig = build_sim_rig(SimRigSettings(perception="model"), scene=scene)
    WORLD.clear()
    WORLD["world"] = world
    with rig:
        yield world, rig
    WORLD.clear()


def _executor(rig, **cfg):
    return TaskExecutor(rig, ExecutorConfig(skill="test_outcomes_teleport", **cfg))


def test_a_blocked_single_command_succeeds_by_parking_and_putting_back(desk):
    world, rig = desk
    bottle0 = world.object_pose("bottle").to_pose2d()
    goals, report = run_command(rig, "move the mug to region 1", executor=_executor(rig))
    kinds = [(r.object, r.kind) for r in report.results]
    assert kinds == [("bottle", "park"), ("mug", "place"), ("bottle", "place")], kinds
    assert report.success and report.status == "succeeded"
    assert report.objects["mug"].status == "placed" and report.objects["bottle"].status == "restored"
    assert report.objects["shelf"].status == "untouched" and report.objects["tray"].status == "untouched"
    assert world.object_pose("bottle").to_pose2d().distance_to(bottle0) < 0.01
    data = report.to_dict()  # every object of the scene, with start, final, goal and status
    assert set(data["objects"]) == {"mug", "bottle", "shelf", "tray"}
    assert data["objects"]["mug"]["goal"] is not None and data["objects"]["bottle"]["goal"] is None
    json.dumps(data)


def test_with_no_room_to_park_the_command_is_refused_before_anything_moves(desk):
    world, rig = desk
    before = {n: world.object_pose(n).to_pose2d() for n in ("mug", "bottle")}
    cfg = PlannerConfig(move_bystanders=False)
    goals, report = run_command(rig, "move the mug to region 1", executor=_executor(rig, planner=cfg))
    assert report.status == "refused" and not report.success and report.results == []
    assert "mug blocked by bottle" in report.message
    assert all(world.object_pose(n).to_pose2d().distance_to(p) < 1e-6 for n, p in before.items())
    from dexmove_app.cli._common import ExitCode, exit_code_for

    assert exit_code_for(PlanningError("x")) == ExitCode.FAILED  # "could not be done", not "bad input"


def test_a_toppled_neighbour_is_reported_taken_out_and_never_retried(desk):
    world, rig = desk
    WORLD["topple"] = ("mug", "tray")
    goals = [MoveGoal(object="mug", x=-0.15, y=0.1), MoveGoal(object="bottle", x=0.3, y=0.0)]
    report = _executor(rig).run(goals)
    assert not report.success and report.status == "failed"
    assert report.objects["tray"].status == "toppled"
    assert "toppled during 'place mug'" in report.objects["tray"].note
    toppled = [i for i in report.incidents if i.kind == "toppled"]
    assert [i.object for i in toppled] == ["tray"] and "place mug" in toppled[0].message
    assert "tray" not in [r.object for r in report.results]  # pushing cannot stand it up: never tried
    assert report.objects["mug"].status == "placed" and report.objects["bottle"].status == "placed"
    assert "tray" in report.summary()


def test_an_object_lost_after_a_move_and_seen_again_upright_was_hidden_not_toppled(desk, monkeypatch):
    """Lost right after a move counts as toppled - until the tracker sees the object again upright: then the
    incident is withdrawn and its goal is planned again (a hand or a neighbour had hidden it)."""
    from dataclasses import replace

    world, rig = desk
    hidden = {"reads": 0}
    read = rig.tracker.read

    def blind_for_a_while():
        frame = read()
        if hidden["reads"] <= 0:
            return frame
        hidden["reads"] -= 1
        objects = dict(frame.objects)
        objects["bottle"] = replace(objects["bottle"], lost=True)
        return replace(frame, objects=objects)

    monkeypatch.setattr(rig.tracker, "read", blind_for_a_while)
    Teleport_execute = Teleport.execute

    def hide_bottle(self, rig_, goal, ctx):
        out = Teleport_execute(self, rig_, goal, ctx)
        if goal.object == "mug":
            hidden["reads"] = 30  # the look after the move and a few more readings
        return out

    monkeypatch.setattr(Teleport, "execute", hide_bottle)
    goals = [MoveGoal(object="mug", x=-0.15, y=0.2), MoveGoal(object="bottle", x=0.3, y=0.0)]
    events = []
    report = TaskExecutor(rig, ExecutorConfig(skill="test_outcomes_teleport"), events=events.append).run(goals)
    said = [e.data.get("message", "") for e in events if e.kind == "info"]
    assert any("bottle toppled during 'place mug'" in m for m in said)  # while it was lost
    assert any("bottle is seen again, upright" in m for m in said)
    assert report.success, report.summary()
    assert report.objects["bottle"].status == "placed" and not report.incidents


def test_the_outcome_fails_when_a_parked_object_is_not_put_back(desk):
    world, rig = desk
    WORLD["refuse"] = ("bottle", 2)  # the park works, the way back does not
    goals, report = run_command(rig, "move the mug to region 1", executor=_executor(rig, max_attempts=2))
    assert report.objects["mug"].status == "placed"
    assert report.objects["bottle"].status == "disturbed"
    assert not report.success and report.status == "failed"
    assert "bottle" in report.summary() and "succeeded" not in report.summary()


def test_tall_objects_go_to_the_tall_skill_unless_a_skill_is_named(desk):
    from tasks.executor import is_tall, is_tippy, pushed_low

    world, rig = desk
    scene = rig.scene
    assert is_tall(scene.object("bottle")) and not is_tall(scene.object("mug")) and not is_tall(scene.object("shelf"))
    assert pushed_low(scene.object("bottle")) and not pushed_low(scene.object("mug"))
    stack = CompoundObject(name="stack", mass=0.05, pose=(0.0, 0.0, 0.0), parts=[  # over its bottom brick's edge
        {"size": (0.064, 0.032, 0.0192), "pos": (-0.012, 0.0, -0.0288), "yaw": 90.0},
        {"size": (0.032, 0.032, 0.0192), "pos": (0.004, 0.0, -0.0096), "yaw": 90.0},
        {"size": (0.048, 0.032, 0.0192), "pos": (0.004, 0.016, 0.0096), "yaw": 0.0}])
    assert not is_tall(stack) and is_tippy(stack) and pushed_low(stack)
    assert not is_tippy(CompoundObject(name="slab", mass=0.05, pose=(0.0, 0.0, 0.0), parts=[
        {"size": (0.064, 0.032, 0.0192), "pos": (0.0, 0.0, 0.0)}]))
    report = TaskExecutor(rig, ExecutorConfig(tall_skill="test_outcomes_teleport")).run(
        [MoveGoal(object="bottle", x=0.25, y=0.0)])
    assert report.success and {r.skill for r in report.results} == {"test_outcomes_teleport"}
    assert report.results[0].to_dict()["skill"] == "test_outcomes_teleport"
    named = _executor(rig, tall_skill="single_contact_push").run([MoveGoal(object="bottle", x=0.1, y=0.0)])
    assert {r.skill for r in named.results} == {"test_outcomes_teleport"}  # a named skill moves everything


@register_skill("test_outcomes_cramped")
class Cramped(MoveSkill):
    """A skill whose hand never has room: every move ends ``crowded`` without touching anything."""

    def execute(self, rig, goal, ctx):
        return SkillResult(False, f"{goal.object}: no room for the hand", metrics={"reason": CROWDED_REASON,
                                                                                    "crowded_by": ["bottle"]})


def test_a_move_the_skill_has_no_room_for_goes_to_the_smaller_hand_uncounted(desk):
    world, rig = desk
    report = TaskExecutor(rig, ExecutorConfig(tall_skill="test_outcomes_teleport", max_attempts=1),
                          skill=get_skill("test_outcomes_cramped")).run([MoveGoal(object="mug", x=-0.15, y=0.2)])
    assert [(r.skill, r.crowded, r.success) for r in report.results] == [
        ("test_outcomes_cramped", True, False), ("test_outcomes_teleport", False, True)]
    assert report.success  # the crowded attempt is not one of max_attempts=1
    # without another skill the crowded attempts count, and the outcome says why
    alone = TaskExecutor(rig, ExecutorConfig(tall_skill=None, max_attempts=2),
                         skill=get_skill("test_outcomes_cramped")).run([MoveGoal(object="mug", x=-0.15, y=-0.2)])
    assert not alone.success and [r.crowded for r in alone.results] == [True, True]
    assert "no room for the hand" in alone.results[-1].message


def test_the_neighbour_that_left_no_room_is_kept_apart_from_the_objects_next_moves(desk):
    """The task's skill has no room for the mug beside the bottle and hands it over (the smaller hand would
    have none either while the bottle stands there). The result names the bottle, so the mug's moves keep
    ``apart_m`` (here 30 cm) from it: the bottle (no goal of its own) is parked first and put back."""
    from tasks.planner import PlannerConfig as Planner

    world, rig = desk
    bottle0 = world.object_pose("bottle").to_pose2d()
    WORLD["crowd"] = ("mug", "bottle")
    cfg = ExecutorConfig(tall_skill="test_outcomes_teleport", planner=Planner(apart_m=0.3))
    report = TaskExecutor(rig, cfg, skill=get_skill("test_outcomes_cramped")).run(
        [MoveGoal(object="mug", x=-0.15, y=0.2)])
    steps = [(r.object, r.kind, r.skill, r.crowded) for r in report.results]
    assert steps == [("mug", "place", "test_outcomes_cramped", True),
                     ("bottle", "park", "test_outcomes_teleport", False),
                     ("mug", "place", "test_outcomes_teleport", False),
                     ("bottle", "place", "test_outcomes_teleport", False)]
    assert report.results[0].crowded_by == ("bottle",)
    assert report.success and report.objects["bottle"].status == "restored"
    assert world.object_pose("bottle").to_pose2d().distance_to(bottle0) < 0.01


def test_an_object_hidden_under_the_hand_is_looked_for_not_called_toppled():
    """The executor's look after a move: a hovering hand hides the mouse's only (top) marker from every
    camera; the executor lifts, steps aside and sees it again instead of reporting it toppled."""
    from hardware.geometry import Pose3D
    from hardware.sim import SimRigSettings, build_sim_rig
    from tasks.executor import ExecutorConfig, TaskExecutor

    world, rig = build_sim_rig(SimRigSettings(perception="model", tracker="aruco"))
    with rig:
        mouse = world.object_pose("mouse")
        top = world.scene.object("mouse").local_bounds()[1][2]
        world.teleport_wrist(Pose3D(mouse.position + [0.0, 0.0, top + 0.22], world.wrist_pose().quat))
        rig.clock.sleep(1 / 30)
        ex = TaskExecutor(rig, ExecutorConfig(skill="single_contact_push"))
        assert ex.seen()["mouse"].lost
        seen = ex.look()
        assert not seen["mouse"].lost and seen["mouse"].pose.distance_to(mouse.to_pose2d()) < 0.01
        assert rig.arm.read_state().wrist_pose.position[2] > mouse.position[2] + top + 0.22 + 0.05  # lifted


def test_a_skill_that_stops_the_robot_ends_the_task_failed_without_moving_again(desk):
    """A sensor failure inside a move latches the stop path: the task ends failed, in one report, with the
    reason and how to go on; nothing is commanded after it (no look aside, no next move)."""
    world, rig = desk
    WORLD["blind"] = "bottle"  # the park of the bottle fails first
    before = {n: world.object_pose(n).to_pose2d() for n in ("mug", "bottle")}
    goals, report = run_command(rig, "move the mug to region 1", executor=_executor(rig))
    assert not report.success and report.status == "failed"
    assert [(r.object, r.kind, r.status) for r in report.results] == [("bottle", "park", "failed")]
    assert "the robot stopped during" in report.message and "clear" in report.message
    assert "cannot see 'bottle'" in report.message
    assert rig.arm.stopped and rig.hand.stopped
    assert all(world.object_pose(n).to_pose2d().distance_to(p) < 1e-3 for n, p in before.items())
    rig.clear_stop()
    WORLD.pop("blind")
    goals, again = run_command(rig, "move the mug to region 1", executor=_executor(rig))
    assert again.success  # cleared: the next command runs

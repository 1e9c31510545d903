"""The skill contract: goal validation before motion, events, cancellation, failures, composition
(``SkillContext.run_skill``), registry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hardware.errors import ConfigError, RegistryError, SafetyError
from hardware.geometry import Pose2D, Pose3D
from hardware.sim import SimRigSettings, build_sim_rig
from skills import (
    CancelToken,
    MoveGoal,
    MoveSkill,
    Skill,
    SkillResult,
    available_skills,
    get_skill,
    is_success,
    register_skill,
    tolerance,
)


@register_skill("test_lift_wrist")
class LiftWrist(MoveSkill):
    """Raise the wrist by 1 cm per step for ``steps`` steps (uses the goal's object only for the check)."""

    def __init__(self, steps: int = 5, bad_at: int | None = None):
        self.steps = steps
        self.bad_at = bad_at

    def execute(self, rig, goal, ctx):
        ctx.phase("push")
        pose = rig.arm.read_state().wrist_pose
        for i in range(self.steps):
            z = pose.position[2] + 0.01 * (i + 1)
            if self.bad_at == i:
                z = float("nan")
            rig.arm.command_wrist_pose(Pose3D(np.array([pose.position[0], pose.position[1], z]), pose.quat))
            rig.clock.sleep(1 / 30)
            ctx.step(z=z)
        return SkillResult(True, "lifted", metrics={"z": z})


@register_skill("test_lift_twice")
class LiftTwice(Skill[MoveGoal]):
    """Runs ``test_lift_wrist`` twice as a sub-skill (by name, then as an instance) and reports both."""

    goal_type = MoveGoal

    def __init__(self, steps: int = 2, sub_goal: dict | None = None):
        self.steps = steps
        self.sub_goal = sub_goal

    def execute(self, rig, goal, ctx):
        first = ctx.run_skill("test_lift_wrist", self.sub_goal or goal, steps=self.steps)
        second = ctx.run_skill(LiftWrist(steps=self.steps), goal)
        return SkillResult(first.success and second.success, "lifted twice",
                           metrics={"z": second.metrics["z"], "statuses": f"{first.status},{second.status}"})


@register_skill("test_bad_composition")
class BadComposition(LiftTwice):
    """Passes options together with a skill instance: refused."""

    def execute(self, rig, goal, ctx):
        return ctx.run_skill(LiftWrist(), goal, steps=3)


@pytest.fixture(scope="module")
def rig():
    world, rig = build_sim_rig(SimRigSettings(perception="model"))
    with rig:
        yield world, rig


def test_run_emits_events_and_returns_result(rig):
    world, r = rig
    events = []
    res = get_skill("test_lift_wrist", steps=3).run(r, {"object": "book", "x": 0.0, "y": 0.0, "yaw": 0.0}, events.append)
    assert res.success and res.status == "succeeded"
    kinds = [e.kind for e in events]
    assert kinds[0] == "start" and kinds[-1] == "done" and kinds.count("step") == 3
    assert events[1].data["phase"] == "push"
    assert res.duration_s == pytest.approx(3 / 30, abs=1e-6)


@pytest.mark.parametrize("goal, message", [
    ({"object": "piano", "x": 0.0, "y": 0.0}, "unknown object 'piano'; objects on this rig"),
    ({"object": "book", "x": 2.0, "y": 0.0}, "off the table"),
    ({"object": "book", "x": float("nan"), "y": 0.0}, "x: Input should be a finite number"),
    ({"object": "book", "x": 0.0}, "y: Field required"),
])
def test_bad_goals_are_rejected_before_motion(rig, goal, message):
    world, r = rig
    t0 = world.time
    wrist = world.wrist_pose().position.copy()
    with pytest.raises(ConfigError, match=message):
        get_skill("test_lift_wrist").run(r, goal)
    np.testing.assert_array_equal(world.wrist_pose().position, wrist)
    assert world.time == t0


def test_cancellation_stops_cleanly(rig):
    world, r = rig
    token = CancelToken()
    seen = []

    def on_event(e):
        seen.append(e.kind)
        if e.kind == "step":
            token.cancel("operator pressed stop")

    res = get_skill("test_lift_wrist", steps=10).run(r, MoveGoal(object="book", x=0.0, y=0.0), on_event, token)
    assert res.status == "cancelled" and not res.success and "operator pressed stop" in res.message
    assert seen.count("step") == 1 and seen[-1] == "done"
    assert r.arm.stopped
    r.clear_stop()


def test_device_failure_becomes_failed_result(rig):
    world, r = rig
    res = get_skill("test_lift_wrist", steps=3, bad_at=1).run(r, MoveGoal(object="book", x=0.0, y=0.0))
    assert res.status == "failed" and "SafetyError" in res.message
    assert r.arm.stopped
    r.clear_stop()
    with pytest.raises(SafetyError):  # SafetyError is what the arm raised; the skill turned it into a result
        r.arm.command_wrist_pose(Pose3D(np.array([0.0, 0.0, float("nan")]), np.array([0.0, 1.0, 0.0, 0.0])))


def test_run_skill_nests_the_sub_skills_events_and_returns_its_result(rig):
    world, r = rig
    events = []
    z0 = world.wrist_pose().position[2]
    res = get_skill("test_lift_twice").run(r, MoveGoal(object="book", x=0.0, y=0.0), events.append)
    assert res.success and res.metrics["statuses"] == "succeeded,succeeded"
    assert res.metrics["z"] > z0 + 0.02 + 1e-3  # the second run started above, where the first one left the wrist
    assert [(e.skill, e.kind) for e in events if e.kind in ("start", "done")] == [
        ("test_lift_twice", "start"), ("test_lift_twice/test_lift_wrist", "start"),
        ("test_lift_twice/test_lift_wrist", "done"), ("test_lift_twice/test_lift_wrist", "start"),
        ("test_lift_twice/test_lift_wrist", "done"), ("test_lift_twice", "done")]
    steps = [e for e in events if e.kind == "step"]
    assert len(steps) == 4 and all(e.path == ("test_lift_twice", "test_lift_wrist") for e in steps)
    assert res.duration_s == pytest.approx(4 / 30, abs=1e-6)


def test_cancelling_a_sub_skill_cancels_its_caller(rig):
    world, r = rig
    token = CancelToken()
    seen = []

    def on_event(e):
        seen.append((e.skill, e.kind))
        if e.kind == "step":
            token.cancel("operator pressed stop")

    res = get_skill("test_lift_twice", steps=10).run(r, MoveGoal(object="book", x=0.0, y=0.0), on_event, token)
    assert res.status == "cancelled" and "operator pressed stop" in res.message
    assert seen.count(("test_lift_twice/test_lift_wrist", "step")) == 1  # the second sub-skill never ran
    assert seen.count(("test_lift_twice/test_lift_wrist", "start")) == 1
    assert seen[-1] == ("test_lift_twice", "done") and r.arm.stopped
    r.clear_stop()


def test_run_skill_checks_the_sub_goal_and_its_options(rig):
    world, r = rig
    wrist = world.wrist_pose().position.copy()
    with pytest.raises(ConfigError, match="test_lift_wrist.*invalid goal|unknown object 'piano'"):
        get_skill("test_lift_twice", sub_goal={"object": "piano", "x": 0.0, "y": 0.0}).run(
            r, MoveGoal(object="book", x=0.0, y=0.0))
    np.testing.assert_array_equal(world.wrist_pose().position, wrist)
    with pytest.raises(ConfigError, match="run_skill takes options only with a skill name"):
        get_skill("test_bad_composition").run(r, MoveGoal(object="book", x=0.0, y=0.0))


def test_registry_lists_known_skills():
    assert "test_lift_wrist" in available_skills()
    with pytest.raises(RegistryError, match="unknown skill 'nope'; registered skills: .*test_lift_wrist"):
        get_skill("nope")
    with pytest.raises(RegistryError, match="already registered"):
        register_skill("test_lift_wrist")(type("Other", (LiftWrist,), {}))


def test_goal_yaw_wraps_and_success_rule():
    assert MoveGoal(object="a", x=0, y=0, yaw=3 * math.pi / 2).yaw == pytest.approx(-math.pi / 2)
    start, target = Pose2D(0, 0, 0), Pose2D(0.3, 0.0, math.radians(60))
    tol = tolerance(start, target)
    assert tol.pos_m == pytest.approx(0.03) and tol.yaw_rad == pytest.approx(math.radians(6))
    assert tolerance(Pose2D(0, 0, 0), Pose2D(0.05, 0, 0)).pos_m == pytest.approx(0.01)  # 1 cm floor
    assert tolerance(Pose2D(0, 0, 0), Pose2D(0.05, 0, 0)).yaw_rad == pytest.approx(math.radians(3))
    goal = MoveGoal.at("a", target)
    assert is_success(start, goal, Pose2D(0.28, 0.01, math.radians(56)))
    assert not is_success(start, goal, Pose2D(0.26, 0.0, math.radians(60)))
    assert not is_success(start, goal, Pose2D(0.3, 0.0, math.radians(60)), self_collision=True)
    assert is_success(start, goal, Pose2D(0.26, 0.0, math.radians(58)), rule="corn")
    # a free yaw: only the position counts
    assert not is_success(start, goal, Pose2D(0.3, 0.0, math.radians(-90)))
    assert is_success(start, MoveGoal.at("a", target, yaw_free=True), Pose2D(0.3, 0.0, math.radians(-90)))
    with pytest.raises(ConfigError, match="unknown success rule"):
        tolerance(start, target, rule="strict")

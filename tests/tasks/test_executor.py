"""The executor's logic with a test-only skill: events, verification, bounded retries, stop, rejections."""

from __future__ import annotations

import numpy as np
import pytest

from hardware.errors import ConfigError, RegistryError
from hardware.geometry import Pose3D
from hardware.sim import SimRigSettings, build_sim_rig
from skills import (
    TOPPLED_REASON,
    CancelToken,
    MoveGoal,
    MoveSkill,
    SkillResult,
    register_skill,
)
from tasks import DEFAULT_SKILL, SKILL_PREFERENCE, ExecutorConfig, TaskExecutor, make_skill


@register_skill("test_tasks_wiggle")
class Wiggle(MoveSkill):
    """Moves the wrist up and down through the arm interface and claims success without touching the object."""

    def execute(self, rig, goal, ctx):
        ctx.phase("push")
        pose = rig.arm.read_state().wrist_pose
        for i in range(4):
            z = pose.position[2] + 0.01 * (1 + i % 2)
            rig.arm.command_wrist_pose(Pose3D(np.array([pose.position[0], pose.position[1], z]), pose.quat))
            rig.clock.sleep(1 / 30)
            ctx.step(z=z)
        return SkillResult(True, "wiggled", metrics={"time_s": 4 / 30})


@pytest.fixture(scope="module")
def rig():
    world, rig = build_sim_rig(SimRigSettings(perception="model"))
    with rig:
        yield world, rig


def test_verification_catches_a_skill_that_claims_success(rig):
    world, r = rig
    events = []
    ex = TaskExecutor(r, ExecutorConfig(skill="test_tasks_wiggle", max_attempts=2), events.append)
    report = ex.run([MoveGoal(object="book", x=-0.05, y=-0.22)])
    assert not report.success and report.status == "failed"
    assert [res.attempt for res in report.results] == [1, 2]  # bounded: two failed tries, then it gives up
    assert all(not res.success and res.pos_err_m == pytest.approx(0.10, abs=0.005) for res in report.results)
    kinds = [e.kind for e in events]
    assert kinds[0] == "plan" and kinds[-1] == "done"
    assert kinds.count("step_start") == 2 and kinds.count("step_done") == 2
    skill_events = [e.skill_event.kind for e in events if e.kind == "skill"]
    assert skill_events.count("start") == 2 and "step" in skill_events  # skill phases reach the UI
    assert report.to_dict()["results"][0]["object"] == "book"
    # the report and the plan event name the skill that moved the object
    assert report.skill == report.to_dict()["skill"] == events[0].data["skill"] == "test_tasks_wiggle"


def test_stop_leaves_a_clean_cancelled_report(rig):
    world, r = rig
    token = CancelToken()

    def on_event(e):
        if e.kind == "skill" and e.skill_event.kind == "step":
            token.cancel("stop key")

    ex = TaskExecutor(r, ExecutorConfig(skill="test_tasks_wiggle"), on_event, token)
    report = ex.run([MoveGoal(object="book", x=-0.05, y=-0.22), MoveGoal(object="mouse", x=0.05, y=0.2)])
    assert report.status == "cancelled" and not report.success and "stop key" in report.message
    assert len(report.results) == 1 and report.results[0].status == "cancelled"
    assert r.arm.stopped  # the skill stopped the robot
    r.clear_stop()


def test_bad_goals_and_skills_are_rejected_before_motion(rig):
    world, r = rig
    t0 = world.time
    with pytest.raises(ConfigError, match="no goals"):
        TaskExecutor(r).run([])
    with pytest.raises(RegistryError, match="unknown skill 'nope'"):
        TaskExecutor(r, ExecutorConfig(skill="nope")).run([MoveGoal(object="book", x=0.0, y=-0.2)])
    with pytest.raises(ConfigError, match="max_attempts must be >= 1"):
        TaskExecutor(r, ExecutorConfig(max_attempts=0))
    assert world.time == t0


def test_default_skill_falls_back_in_order():
    assert SKILL_PREFERENCE[0] == DEFAULT_SKILL == "move_object_to_pose"
    assert "single_contact_push" in SKILL_PREFERENCE
    skill = make_skill()
    assert skill.name in SKILL_PREFERENCE


GOALS_SEEN: list[MoveGoal] = []


@register_skill("test_tasks_record_goal")
class RecordGoal(MoveSkill):
    """Records the goal it is given and moves nothing."""

    def execute(self, rig, goal, ctx):
        GOALS_SEEN.append(goal)
        return SkillResult(False, "recorded", metrics={"time_s": 0.0})


def test_a_cylinders_goal_leaves_its_yaw_free_and_a_box_goal_does_not(rig):
    world, r = rig
    GOALS_SEEN.clear()
    ex = TaskExecutor(r, ExecutorConfig(skill="test_tasks_record_goal", max_attempts=1))
    ex.run([MoveGoal(object="large can", x=0.25, y=-0.2, yaw=0.7)])
    ex.run([MoveGoal(object="book", x=-0.05, y=-0.22, yaw=0.2)])
    can, book = GOALS_SEEN
    assert can.yaw_free and not book.yaw_free
    assert book.yaw == pytest.approx(0.2)
    assert MoveGoal(object="book", x=0.0, y=0.0).yaw_free is False  # the default: the yaw counts


def test_the_default_skill_falls_back_only_when_its_checkpoints_are_absent_and_says_so(tmp_path, monkeypatch):
    from tasks import choose_skill

    monkeypatch.setenv("DEXMOVE_CHECKPOINTS", str(tmp_path))  # nothing installed
    choice = choose_skill()
    assert choice.skill.name == "single_contact_push"
    assert "instead of move_object_to_pose" in choice.warning and "not installed" in choice.warning
    with pytest.raises(ConfigError, match="not installed"):  # asked for by name: no fallback
        choose_skill("move_object_to_pose")


def test_a_damaged_checkpoint_never_falls_back_and_run_exits_2_naming_the_file(tmp_path, monkeypatch):
    import shutil

    from typer.testing import CliRunner

    from dexmove_app.cli.main import app
    from skills.dexmove.networks import default_checkpoint_dir
    from tasks import choose_skill

    for name in ("contact", "tafonet", "policy"):
        shutil.copytree(default_checkpoint_dir() / name, tmp_path / name)
    weights = tmp_path / "policy" / "weights.safetensors"
    raw = bytearray(weights.read_bytes())
    raw[-10] ^= 0xFF
    weights.write_bytes(bytes(raw))
    monkeypatch.setenv("DEXMOVE_CHECKPOINTS", str(tmp_path))
    with pytest.raises(ConfigError, match="SHA-256"):
        choose_skill()
    res = CliRunner().invoke(app, ["run", "move the book 5 cm forward"])
    assert res.exit_code == 2, res.output
    flat = " ".join(res.output.replace("│", " ").split())
    assert "weights.safetensors" in flat and "SHA-256" in flat
    assert "single_contact_push" not in res.output  # no silent fallback to the pusher


def test_an_object_the_tracker_has_never_seen_stands_where_the_scene_file_puts_it():
    """A tracker that never saw an object reports a placeholder pose (the origin): the executor grounds and
    plans with the scene file's pose instead, and keeps it lost."""
    world, rig = build_sim_rig(SimRigSettings(perception="model", tracker="exact", tracker_dropout_prob=1.0))
    with rig:
        seen = TaskExecutor(rig).seen()
    for obj in rig.scene.objects:
        assert seen[obj.name].lost and seen[obj.name].pose == obj.pose2d, obj.name


@register_skill("test_tasks_says_toppled")
class SaysToppled(MoveSkill):
    """Touches nothing and reports that its object toppled (the skills' ``reason`` contract)."""

    def execute(self, rig, goal, ctx):
        rig.clock.sleep(1 / 30)
        return SkillResult(False, f"{goal.object!r} toppled (tilted 27 deg)", metrics={"reason": TOPPLED_REASON})


def test_an_object_its_skill_saw_topple_is_out_of_the_plan_and_never_retried():
    """The skill's own topple verdict counts even when the tracker's tilt is under the executor's 30 deg."""
    world, rig = build_sim_rig(SimRigSettings(perception="model", tracker="exact"))
    with rig:
        p = rig.tracker.read()["book"].pose2d
        report = TaskExecutor(rig, ExecutorConfig(skill="test_tasks_says_toppled", max_attempts=3)).run(
            [MoveGoal(object="book", x=p.x + 0.1, y=p.y)])
    assert not report.success
    assert [r.object for r in report.results] == ["book"]  # one attempt, no retry
    assert report.results[0].object_toppled
    assert any(i.kind == "toppled" and i.object == "book" for i in report.incidents)

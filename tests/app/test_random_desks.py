"""Random desks: the generator, the random tasks, the judge of the true final state, and the resumable
benchmark (with a test-only skill that never moves anything, so every task fails and is written out)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from dexmove_app.benchmarks.random_desks import judge, run_random_desks, summarize
from hardware.errors import ConfigError
from hardware.geometry import Pose2D
from hardware.scene import load_scene, load_scene_text
from hardware.scene.desks import CATEGORIES, HOME_KEEP_OUT, TALL_OR_FLAT, random_desk, write_scene
from hardware.scene.polygon import circle_polygon, polygon_distance
from skills import MoveGoal, MoveSkill, SkillResult, register_skill
from tasks import SceneState, parse_command
from tasks.layout import load_layout
from tasks.placement import PlacementConfig
from tasks.random_tasks import PARSE_MARGIN_GAP_M, random_tasks

CALLS: list[str] = []


@register_skill("test_random_desks_idle")
class Idle(MoveSkill):
    """Claims nothing and moves nothing: every goal stays unreached."""

    def execute(self, rig, goal, ctx):
        CALLS.append(goal.object)
        rig.clock.sleep(0.05)
        return SkillResult(False, "idle", metrics={"time_s": 0.05})


@pytest.mark.parametrize("seed", [0, 1, 7, 12345])
def test_a_random_desk_is_seeded_apart_and_mixed(seed, tmp_path):
    a, b = random_desk(seed, mesh_dir=tmp_path), random_desk(seed, mesh_dir=tmp_path)
    assert a.model_dump() == b.model_dump()
    assert 5 <= len(a.objects) <= 9 and 2 <= len(a.regions) <= 3
    kinds = [k.strip() for k in a.description.split("(")[1].rstrip(")").split(",")]
    assert set(kinds) <= set(CATEGORIES)
    assert sum(k in TALL_OR_FLAT for k in kinds) >= math.ceil(len(kinds) / 4)
    fps = [o.footprint() for o in a.objects]
    hx, hy = a.table.half_extents
    keep_out = circle_polygon(*HOME_KEEP_OUT)
    for i, f in enumerate(fps):
        assert np.all(np.abs(f) <= [hx, hy])
        assert polygon_distance(f, keep_out) > 0  # never under the hand's home pose
        for g in fps[i + 1:]:
            assert polygon_distance(f, g) >= 0.03 - 1e-6
    path = write_scene(a, tmp_path / "desk.yaml")  # written the way dexmove tidy reads it back
    assert load_scene(path).model_dump()["objects"] == a.model_dump()["objects"]


def test_random_tasks_move_two_to_five_and_their_commands_parse(tmp_path):
    scene = random_desk(3, mesh_dir=tmp_path)
    tasks = random_tasks(scene, 3, commands=2)
    layout = tasks[0]
    assert layout.kind == "layout" and 1 <= len(layout.targets) <= 5 and set(layout.named) == set(layout.targets)
    for t in tasks[1:]:
        assert t.kind == "command" and len(t.named) == 1
        goals = parse_command(t.text, SceneState(scene)).goals
        assert {g.object for g in goals} == set(t.named)  # the command names what it moves
        parse_command(t.text, SceneState(scene), placement=PlacementConfig(gap_m=PARSE_MARGIN_GAP_M))  # room to spare
    assert [t.text for t in random_tasks(scene, 3, commands=2)] == [t.text for t in tasks]


SCENE = """\
name: judged
table: {size: [1.0, 0.8]}
objects:
  - {name: box, shape: box, size: [0.1, 0.1, 0.05], mass: 0.2, pose: [0.0, 0.0, 0]}
  - {name: can, shape: cylinder, size: [0.03, 0.1], mass: 0.2, pose: [0.3, 0.0, 0]}
  - {name: book, shape: box, size: [0.2, 0.15, 0.02], mass: 0.3, pose: [-0.3, 0.0, 0]}
"""


def test_the_judge_reads_the_true_final_state():
    scene = load_scene_text(SCENE)
    start = {o.name: o.pose2d for o in scene.objects}
    goal = MoveGoal(object="box", x=0.0, y=0.2)
    final = {**start, "box": Pose2D(0.0, 0.2, 0.0)}
    flat = dict.fromkeys(start, 0.0)
    ok = judge(scene, start, final, flat, [goal], ("box",))
    assert ok["success"] and ok["objects"]["box"]["status"] == "placed" and ok["goals_reached"] == 1
    assert ok["objects"]["can"]["status"] == "untouched"
    nudged = judge(scene, start, {**final, "book": Pose2D(-0.3, 0.04, 0.0)}, flat, [goal], ("box",))
    assert not nudged["success"] and nudged["disturbed"] == ["book"]
    tipped = judge(scene, start, final, {**flat, "can": 85.0}, [goal], ("box",))
    assert not tipped["success"] and tipped["toppled"] == ["can"]
    turned = judge(scene, start, {**final, "can": Pose2D(0.3, 0.0, 2.0)}, flat, [goal], ("box",))
    assert turned["success"]  # an upright cylinder's yaw cannot be seen
    wrong = judge(scene, start, final, flat, [goal], ("book",))
    assert not wrong["success"] and wrong["wrong_object"] == ["box"]
    short = judge(scene, start, start, flat, [goal], ("box",))
    assert not short["success"] and short["objects"]["box"]["status"] == "failed"


def test_the_benchmark_writes_failures_for_replay_and_resumes(tmp_path):
    CALLS.clear()
    seen: list[tuple[int, int]] = []
    out = tmp_path / "rd"
    res = run_random_desks(1, seed=5, out=out, commands=1, skill="test_random_desks_idle",
                           on_task=lambda done, total, rec: seen.append((done, total)))
    assert res["tasks"] == 2 and seen[-1] == (2, 2)
    assert res["task_success"] == 0.0 and res["wrong_object"] == 0 and res["toppled"] == 0.0
    assert len(res["failures"]) == 2 and CALLS  # the idle skill was asked to move something
    assert set(res) >= {"task_success", "goals_reached", "neighbours_disturbed", "toppled", "refused",
                        "mean_task_s", "per_category"}
    lines = (out / "results.jsonl").read_text().splitlines()
    assert len(lines) == 3  # identity + one line per task
    folders = sorted((out / "failures").iterdir())
    assert len(folders) == 2
    layout = load_layout(folders[0] / "layout.yaml")  # `dexmove tidy` reads it as written
    assert layout.scene.name.startswith("desk_") and layout.targets
    assert json.loads((folders[0] / "task.json").read_text())["success"] is False
    calls = len(CALLS)
    again = run_random_desks(1, seed=5, out=out, commands=1, skill="test_random_desks_idle")
    assert len(CALLS) == calls  # resumed: nothing ran again
    assert again["task_success"] == res["task_success"] and again["tasks"] == 2
    assert summarize([], 0, 5, out)["tasks"] == 0


def test_a_command_the_tracked_poses_make_impossible_is_recorded_rejected(tmp_path, monkeypatch):
    """Parsed again on the robot's tracked poses, a drawn command may ask for an overlap: the task is recorded
    as rejected (a failure, the robot did not move), and the benchmark goes on."""
    import dexmove_app.benchmarks.random_desks as rd

    scene = random_desk(3, mesh_dir=tmp_path)
    task = random_tasks(scene, 3, commands=1)[1]

    def overlapping(rig, text, executor=None, **kw):
        raise ConfigError(f"{text}: the target would overlap a neighbour")

    monkeypatch.setattr(rd, "run_command", overlapping)
    rec = rd.run_task(task, sim_seed=1, skill="test_random_desks_idle", perception="model")
    assert rec["rejected"] and not rec["refused"] and not rec["success"] and rec["message"].startswith("rejected:")
    assert all(o["status"] == "untouched" for o in rec["objects"].values())
    assert summarize([rec], 1, 3, tmp_path)["rejected"] == 1.0

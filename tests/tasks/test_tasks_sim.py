"""Each task end to end in simulation on the default scene with the single-contact pushing skill, and the desk tidy with DexMove.

Kept short: small moves; the full six-object tidy runs too (about 45 s simulated, a few seconds here)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from hardware.geometry import Pose2D
from hardware.sim import SimRigSettings, build_sim_rig
from tasks import ExecutorConfig, TaskExecutor, load_layout, run_command, tidy

pytest.importorskip("skills.single_contact_push")

SKILL = ExecutorConfig(skill="single_contact_push")
DESK_TIDY = Path(__file__).resolve().parents[2] / "tasks" / "data" / "desk_tidy.yaml"


def _rig(scene=None):
    """The task layer's logic on the fast pusher: the exact tracker (under the ArUco model the pusher's hand
    hides a small object's only marker on every stroke; the skill benchmarks measure that)."""
    return build_sim_rig(SimRigSettings(perception="model", tracker="exact"), scene=scene)


def test_sorting_in_sim():
    world, rig = _rig()
    with rig:
        goals, report = run_command(rig, "sort the cans by size", config=SKILL)
        assert [g.object for g in goals.goals] == ["large can", "small can"]
        assert report.success, report.to_dict()
        scene = rig.scene
        assert scene.region("region 1").contains(world.object_pose("large can").position[:2])
        assert scene.region("region 2").contains(world.object_pose("small can").position[:2])


def test_handover_and_put_back_in_sim():
    world, rig = _rig()
    with rig:
        ex = TaskExecutor(rig, SKILL)
        goals, report = run_command(rig, "hand the small can to the person", executor=ex)
        assert report.success, report.to_dict()
        xy = world.object_pose("small can").position[:2]
        assert xy[0] > 0.42  # at the far edge, towards the person at x = 0.7
        goals, report = run_command(rig, "put it back", executor=ex)  # the session remembers "it" and where
        assert goals.goals[0].object == "small can" and report.success
        assert Pose2D(*world.object_pose("small can").position[:2], 0).distance_to(Pose2D(0.2, 0.2, 0)) < 0.02


def test_full_desk_tidy_with_a_cycle_and_a_drift():
    layout = load_layout(DESK_TIDY)
    world, rig = _rig(layout.scene)
    events = []
    knocked = []

    def on_event(e):
        events.append(e)
        # after the keyboard is placed, knock it 4 cm off its target: the executor must notice and redo it
        if e.kind == "step_done" and e.data["result"]["object"] == "keyboard" and not knocked:
            knocked.append(True)
            p = world.object_pose("keyboard").to_pose2d()
            world.set_object_pose("keyboard", Pose2D(p.x - 0.04, p.y, p.yaw))

    with rig:
        report = tidy(rig, layout, SKILL, on_event)
    assert report.success, json.dumps(report.to_dict(), indent=1)
    assert all(v["reached"] for v in report.final.values()) and len(report.final) == 6
    kinds = [r.kind for r in report.results]
    assert "park" in kinds  # the mouse / small can swap needs a parking spot
    replans = [e for e in events if e.kind == "replan"]
    assert replans and "keyboard" in replans[0].data["off_target"]
    assert [r.object for r in report.results].count("keyboard") >= 2


def test_run_cli_json_contract():
    result = CliRunner().invoke(__import__("dexmove_app.cli.main", fromlist=["app"]).app,
                                ["run", "move the large can 10 cm forward", "--skill", "single_contact_push",
                                 "--json"])
    assert result.exit_code == 0, result.output
    out = json.loads(result.stdout)
    assert out["success"] is True and out["goals"][0]["object"] == "large can"
    r = out["results"][0]
    assert {"object", "success", "pos_err_m", "yaw_err_deg", "time_s"} <= set(r) and r["pos_err_m"] < 0.01


def test_execution_benchmark_runs_commands_end_to_end():
    from tasks.run_bench import run_execution_bench

    res = run_execution_bench(lambda scene: _rig(scene)[1], config=SKILL, limit=2)
    assert res["n"] == 2 and res["success_rate"] == 1.0 and res["sim_s"] > 1.0
    assert res["by_kind"] == {"displacement": 1.0} and res["failures"] == []


def test_the_dexmove_skill_tidies_the_desk_without_disturbing_what_it_placed():
    """The shipped DexMove networks on the six-object tidy: an object left next to another may still leave it
    (before: no collision-free order was left after a neighbour was nudged), and the transit crosses above
    the neighbours."""
    layout = load_layout(DESK_TIDY)
    world, rig = _rig(layout.scene)
    with rig:
        report = tidy(rig, layout, ExecutorConfig(skill="move_object_to_pose"))
    assert report.success, json.dumps(report.to_dict(), indent=1)
    assert all(v["reached"] for v in report.final.values()) and len(report.final) == 6
    # at most one move needed a second try; a 'crowded' attempt (no room for the hand) touched nothing
    assert sum(not r.success and not r.crowded for r in report.results) <= 1

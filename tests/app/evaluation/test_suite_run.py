"""The suite end to end on the simulator: one trial per cell with the single-contact baseline on one
object, shared runs, resume, methods that cannot run, and the uneven surface's physics."""

from __future__ import annotations

import json
import math

import pytest
from typer.testing import CliRunner

from dexmove_app.cli.main import app
from dexmove_app.evaluation import SkillsBackend
from dexmove_app.evaluation.suite import RunSpec, SuiteConfig, run_cells, trial_world_scene
from dexmove_app.evaluation.suite_tables import SUITE_TABLES, build_cells, run_suite
from dexmove_app.rig import load_scene_arg
from hardware.errors import ConfigError
from hardware.scene.variants import ShimConfig

FAST = SuiteConfig(trials=1, methods=("single_contact_push",), objects=("book",), timeout_s=15.0)


class RefusingBackend(SkillsBackend):
    """The real skills, except that ``dexmove`` cannot be made (as when its checkpoints are missing)."""

    def make_skill(self, method, options):
        if method.name == "dexmove":
            raise ConfigError("checkpoint 'contact' not found in /nowhere")
        return super().make_skill(method, options)


@pytest.fixture(scope="module")
def suite(tmp_path_factory):
    out = tmp_path_factory.mktemp("suite")
    return out, run_suite("all", FAST, SkillsBackend(), workers=1, out=out / "runs")


def test_every_table_runs_end_to_end(suite):
    _, result = suite
    assert result["tables"] == list(SUITE_TABLES)
    assert len(result["cells"]) == len(build_cells("all", FAST))
    assert all(c["n"] == 1 and c["method"] == "single_contact_push" for c in result["cells"])
    # shared runs: Table 4's sigma = 0 and the robustness reference cells reuse Table 3's run
    assert len(result["runs"]) == result["plan"]["runs"] < len(result["cells"])
    t3 = next(c for c in result["cells"] if c["table"] == "table3")
    same = [c for c in result["cells"] if c.get("run_id") == t3["run_id"]]
    assert {c["table"] for c in same} == {"table3", "table4", "robustness"}
    # every record is a real, judged trial on the right object
    for run in result["runs"].values():
        (rec,) = run["trials"]
        assert rec["object"] == "book" and rec["control_steps"] > 30 and math.isfinite(rec["pos_err_m"])
        if rec["success"]:  # judged by the paper's rule on the true final pose
            assert rec["pos_err_m"] <= max(0.1 * rec["distance_m"], 0.01) + 1e-6 and not rec["self_collision"]
    t1 = [c for c in result["cells"] if c["table"] == "table1"]
    assert all(c["success_rate"] in (0.0, 1.0) and c["successes"] == int(c["success_rate"]) for c in t1)
    noisy = next(c for c in result["cells"] if c["table"] == "table4" and c["sigma"] == 0.4)
    assert result["runs"][noisy["run_id"]]["spec"]["tactile_noise_std"] == 0.4
    assert result["tafonet_mse"]["available"] is False and "checkpoint" in result["tafonet_mse"]["reason"]
    assert result["timing"]["trials_run_now"] == result["plan"]["trials"]


def test_resume_reads_every_trial_back(suite):
    out, first = suite
    again = run_suite("all", FAST, SkillsBackend(), workers=1, out=out / "runs")
    assert again["timing"]["trials_run_now"] == 0
    assert again["timing"]["resumed_trials"] == first["timing"]["trials"]
    assert again["cells"] == first["cells"]


def test_methods_that_cannot_run_are_an_error_or_reported():
    cells = build_cells("table3", SuiteConfig(trials=1, methods=("dexmove", "single_contact_push"),
                                               objects=("mouse",), timeout_s=10.0))
    with pytest.raises(ConfigError, match=r"dexmove: checkpoint 'contact' not found.*--skip-unavailable"):
        run_cells(cells, RefusingBackend())
    res = run_cells(cells, RefusingBackend(), skip_unavailable=True)
    by_method = {c["method"]: c for c in res["cells"]}
    assert "not found" in by_method["dexmove"]["unavailable"] and by_method["dexmove"]["n"] == 0
    assert by_method["single_contact_push"]["n"] == 1 and "unavailable" not in by_method["single_contact_push"]
    assert res["unavailable"] == {"dexmove": "checkpoint 'contact' not found in /nowhere"}


def test_the_object_starts_on_its_shims():
    from hardware.sim import SimWorld

    run = RunSpec("single_contact_push", ("book",), 1, surface="uneven", shims=ShimConfig(height_m=(0.006, 0.006)))
    trial = run.make_trials(load_scene_arg("default"))[0]
    world = SimWorld(trial_world_scene(run, trial))
    rest_z = load_scene_arg("default").object("book").rest_height()
    world.advance(0.3)
    pose = world.object_pose("book")
    tilt = math.degrees(math.acos(min(1.0, pose.rotation[2, 2])))
    assert pose.position[2] > rest_z + 0.002 or tilt > 1.0  # lifted onto the 6 mm shim(s), settled
    assert float(abs(world.object_velocity("book")).max()) < 0.01
    assert pose.to_pose2d().distance_to(trial.start) < 0.005


def test_cli_suite_plan_and_bad_table(tmp_path):
    runner = CliRunner()
    res = runner.invoke(app, ["eval", "suite", "all", "--plan", "--trials", "30"])
    assert res.exit_code == 0, res.output
    plan = json.loads(res.output)
    assert plan["tables"]["table1"]["cells"] == 18 and plan["trials"] > 1000
    res = runner.invoke(app, ["eval", "suite", "all", "--plan", "--s-per-trial", "3.0", "--workers", "2"])
    est = json.loads(res.output)["estimate"]
    assert est["wall_h"] == round(json.loads(res.output)["trials"] * 3.0 / 2 / 3600, 2)
    res = runner.invoke(app, ["eval", "suite", "table7", "--trials", "1"])
    assert res.exit_code == 2 and "unknown suite table 'table7'" in res.output


def test_workers_do_not_change_results(suite):
    _, serial = suite
    cfg = SuiteConfig(trials=1, methods=("single_contact_push",), objects=("book", "mouse"), timeout_s=15.0)
    pooled = run_suite("table3", cfg, SkillsBackend(), workers=2)
    book = next(c for c in pooled["cells"] if c["object"] == "book")
    (a,) = pooled["runs"][book["run_id"]]["trials"]
    (b,) = serial["runs"][book["run_id"]]["trials"]  # the same run id: the same run

    def same(rec):  # everything but wall-clock durations (the record's and the skill's own)
        return {k: v for k, v in rec.items() if k != "wall_s"} | {"metrics": {
            k: v for k, v in rec["metrics"].items() if k != "wall_s"}}

    assert same(a) == same(b)
    assert pooled["timing"]["trials_run_now"] == 2 and pooled["timing"]["workers"] == 2

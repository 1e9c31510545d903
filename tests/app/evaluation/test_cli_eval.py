"""``dexmove eval`` through Typer's CliRunner."""

from __future__ import annotations

import json

from typer.testing import CliRunner

from dexmove_app.cli.main import app

runner = CliRunner()


def test_eval_json_report():
    res = runner.invoke(app, ["eval", "--trials", "1", "--objects", "book", "--timeout-s", "12", "--json",
                              "--no-progress"])
    assert res.exit_code == 0, res.output
    report = json.loads(res.stdout)
    assert set(report) >= {"success_rate", "mean_time_s", "per_object", "trials", "success_ci95"}
    assert list(report["per_object"]) == ["book"] and report["friction"] == "A" and report["scene"] == "dexmove_desk"
    assert len(report["trials"]) == 1


def test_eval_rejects_bad_options():
    res = runner.invoke(app, ["eval", "--method", "nope", "--no-progress"])
    assert res.exit_code != 0 and "single_contact_push" in res.output
    res = runner.invoke(app, ["eval", "--friction", "C", "--no-progress"])
    assert res.exit_code == 2 and "'C' is not one of 'A', 'B'" in res.output
    res = runner.invoke(app, ["eval", "--scene", "default", "--friction", "B", "--no-progress"])
    assert res.exit_code == 2 and "--scene and --friction" in res.output


def test_eval_methods_lists_the_registry():
    res = runner.invoke(app, ["eval", "methods", "--json"])
    assert res.exit_code == 0, res.output
    assert "single_contact_push" in [m["name"] for m in json.loads(res.stdout)]

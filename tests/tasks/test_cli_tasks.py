"""``dexmove parse``, ``run`` and ``bench parse`` through Typer's CliRunner: JSON contracts and exit codes."""

from __future__ import annotations

import json

from typer.testing import CliRunner

from dexmove_app.cli.main import app

runner = CliRunner()


def test_parse_json_contract():
    result = runner.invoke(app, ["parse", "move the blue book to region 1", "--json"])
    assert result.exit_code == 0, result.output
    out = json.loads(result.stdout)
    assert set(out) == {"goals", "explanation", "notes"}
    assert out["goals"] == [{"object": "book", "x": 0.38, "y": 0.28, "yaw_deg": 0.0, "yaw_free": False,
                             "explanation": "book to region 1"}]


def test_parse_other_scene_and_text_output():
    result = runner.invoke(app, ["parse", "hand the screwdriver to alice handle first", "--scene", "workshop"])
    assert result.exit_code == 0 and "screwdriver" in result.stdout and "-90.0 deg" in result.stdout


def test_unknown_or_ambiguous_text_exits_2_with_the_candidates():
    result = runner.invoke(app, ["parse", "move the can to region 1", "--json"])
    assert result.exit_code == 2
    assert "which can? candidates: large can, small can" in " ".join(result.output.split())
    result = runner.invoke(app, ["run", "move the piano to region 1", "--json"])
    assert result.exit_code == 2 and "there is no 'piano' on this desk" in " ".join(result.output.split())
    result = runner.invoke(app, ["parse", "move the book", "--scene", "nowhere"])
    assert result.exit_code == 2 and "no such scene" in result.output
    result = runner.invoke(app, ["parse", "move the book", "--parser", "llm"])
    assert result.exit_code == 2 and "--parser llm needs --model" in result.output


def test_run_without_sim_needs_hardware():
    result = runner.invoke(app, ["run", "move the book 5 cm forward", "--no-sim"])
    assert result.exit_code == 2 and "--no-sim needs --hardware" in result.output


def test_a_task_that_runs_and_fails_exits_1(tmp_path):
    # the test-only wiggle skill (registered by test_executor) never moves the object: verification fails
    import tests.tasks.test_executor  # noqa: F401

    result = runner.invoke(app, ["run", "push the book 5 cm forward", "--skill", "test_tasks_wiggle",
                                 "--max-attempts", "1", "--json"])
    assert result.exit_code == 1, result.output
    out = json.loads(result.stdout)
    assert out["success"] is False and out["results"][0]["success"] is False


def test_a_misspelled_name_is_read_and_said_and_a_neighbour_word_exits_2():
    res = runner.invoke(app, ["parse", "move the bok 5 cm forward", "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert out["goals"][0]["object"] == "book" and out["notes"] == ["did you mean 'book'? ('bok' was read as 'book')"]
    res = runner.invoke(app, ["parse", "move the laptop to region 1"])
    assert res.exit_code == 2
    assert "did you mean keyboard" in " ".join(res.output.split())

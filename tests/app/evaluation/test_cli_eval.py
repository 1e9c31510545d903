"""``dexmove eval`` through Typer's CliRunner."""

from __future__ import annotations

import json

import pytest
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
    # camera perception is the default, reported for the run and for every trial
    assert report["perception"] == "camera" and report["trials"][0]["perception"] == "camera"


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


def test_eval_says_trials_are_per_object_and_prints_the_total_first():
    res = runner.invoke(app, ["eval", "--help"])
    assert "Trials per object" in " ".join(res.output.split())
    res = runner.invoke(app, ["eval", "--method", "single_contact_push", "--trials", "1", "--objects", "book,mouse",
                              "--json", "--no-progress", "--timeout-s", "0.5"])
    assert res.exit_code == 0, res.output
    assert "1 trials per object x 2 objects = 2 trials" in res.stderr
    assert len(json.loads(res.stdout)["trials"]) == 2


@pytest.mark.render
def test_eval_films_and_records_trials_and_keeps_only_failures_when_asked(tmp_path):
    pytest.importorskip("rerun")
    from dexmove_app.viz.replay import summarize_recording

    args = ["eval", "--method", "single_contact_push", "--trials", "1", "--objects", "book,mouse", "--json",
            "--no-progress", "--timeout-s", "8"]
    res = runner.invoke(app, [*args, "--video", str(tmp_path / "all"), "--rerun", str(tmp_path / "all.rrd")])
    assert res.exit_code == 0, res.output
    report = json.loads(res.stdout)
    videos = report["recordings"]["videos"]
    assert sorted(p.rsplit("/", 1)[1] for p in videos) == ["book-0.mp4", "mouse-0.mp4"]
    assert all((tmp_path / "all" / v.rsplit("/", 1)[1]).stat().st_size > 10_000 for v in videos)
    rows = summarize_recording(tmp_path / "all.rrd").rows
    assert rows.get("/trials/book-0/world/objects/book", 0) > 0 and rows.get("/trials/mouse-0/phase", 0) > 0
    assert not (tmp_path / "all.parts").exists()  # the per-trial parts were merged and removed

    res = runner.invoke(app, [*args, "--video", str(tmp_path / "fail"), "--only-failures"])
    assert res.exit_code == 0, res.output
    failed = {t["key"].split("/")[0] for t in json.loads(res.stdout)["trials"] if not t["success"]}
    kept = {p.stem.split("-")[0] for p in (tmp_path / "fail").glob("*.mp4")}
    assert failed and failed != {"book", "mouse"}  # one of each: the check below means something
    assert kept == failed  # a video for each failed trial, none for the others
    # the same trials with and without recording: the recording changed no outcome
    assert [t["final"] for t in json.loads(res.stdout)["trials"]] == [t["final"] for t in report["trials"]]


def test_eval_only_failures_needs_something_to_record():
    res = runner.invoke(app, ["eval", "--only-failures", "--no-progress"])
    assert res.exit_code == 2 and "--video and --rerun" in res.output

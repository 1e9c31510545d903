"""``dexmove data export`` through Typer's CliRunner: the summary, the format choice and bad paths."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from dexmove_app.cli.main import app
from tests.dexmove.nets.synthetic import make_store

pytest.importorskip("pyarrow", reason="the LeRobot export needs pyarrow (pip install 'dexmove[lerobot]')")
runner = CliRunner()


def test_export_writes_a_lerobot_dataset_and_prints_a_summary(tmp_path) -> None:
    make_store(tmp_path / "store", episodes=3, frames=10, vary_frames=False)
    res = runner.invoke(app, ["data", "export", str(tmp_path / "store"), "--format", "lerobot", "--out",
                              str(tmp_path / "out"), "--json"])
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout)
    assert summary["format"] == "lerobot v3.0"
    assert (summary["episodes"], summary["frames"], summary["left_out"]) == (3, 30, {})
    assert json.loads((tmp_path / "out/meta/info.json").read_text())["total_frames"] == 30
    res = runner.invoke(app, ["data", "export", str(tmp_path / "store"), "--out", str(tmp_path / "out2")])
    assert res.exit_code == 0, res.output
    assert "3 episodes, 30 frames" in " ".join(res.stdout.split())


def test_export_errors_name_the_problem(tmp_path) -> None:
    res = runner.invoke(app, ["data", "export", str(tmp_path / "store"), "--format", "zarr", "--out",
                              str(tmp_path / "out")])
    assert res.exit_code == 2
    assert "lerobot" in res.output
    res = runner.invoke(app, ["data", "export", str(tmp_path / "missing"), "--out", str(tmp_path / "out")])
    assert res.exit_code == 2
    assert "missing: no DexMove dataset here" in " ".join(res.output.split())

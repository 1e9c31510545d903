"""``dexmove tactile synth | calibrate | view`` and ``dexmove bench tactile`` through Typer's CliRunner."""

from __future__ import annotations

import json

import cv2
import pytest
from typer.testing import CliRunner

from dexmove_app.cli.main import app


@pytest.fixture(scope="module")
def sample_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("sample")
    r = CliRunner().invoke(app, ["tactile", "synth", str(d), "--frames", "16", "--presses", "10"])
    assert r.exit_code == 0, r.output
    return d


def test_calibrate_then_view_a_video(sample_dir, tmp_path):
    lut = tmp_path / "lut.json"
    r = CliRunner().invoke(app, ["tactile", "calibrate", "--images", str(sample_dir / "calib"), "--out", str(lut),
                                 "--json"])
    assert r.exit_code == 0, r.output
    info = json.loads(r.stdout)
    assert info["levels"] >= 8 and info["max_depth_mm"] > 1.5
    png = tmp_path / "view.png"
    r = CliRunner().invoke(app, ["tactile", "view", "--video", str(sample_dir / "index.avi"), "--lut", str(lut),
                                 "--out", str(png), "--frames", "8", "--reference-frames", "4"])
    assert r.exit_code == 0, r.output
    img = cv2.imread(str(png))
    assert img.shape == (480, 1280, 3)
    assert "valid markers" in r.stdout


def test_view_needs_exactly_one_source(sample_dir, tmp_path):
    r = CliRunner().invoke(app, ["tactile", "view", "--lut", str(tmp_path / "x.json"), "--out", "x.png"])
    assert r.exit_code == 2 and "exactly one of --device N or --video FILE" in r.output


def test_calibrate_reports_a_bad_directory(tmp_path):
    r = CliRunner().invoke(app, ["tactile", "calibrate", "--images", str(tmp_path), "--out", str(tmp_path / "l.json")])
    assert r.exit_code == 2 and "presses.json" in r.output


def test_bench_tactile_json_has_the_figures():
    r = CliRunner().invoke(app, ["bench", "tactile", "--json", "--frames", "6", "--seconds", "0.05",
                                 "--calib-presses", "8"])
    assert r.exit_code == 0, r.output
    res = json.loads(r.stdout)
    for key in ("frames_per_s", "marker_err_px", "depth_err_mm", "farneback_frames_per_s", "four_finger_frames_per_s"):
        assert res[key] is not None and res[key] >= 0
    assert res["marker_err_px"] < 0.2

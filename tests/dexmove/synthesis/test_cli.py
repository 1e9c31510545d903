"""``dexmove synth`` and ``dexmove data info|show`` through Typer's CliRunner."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from dexmove_app.cli.main import app

runner = CliRunner()


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "ds"
    res = runner.invoke(app, ["synth", "--out", str(out), "--episodes", "2", "--preset", "tiny", "--keep-rejected",
                              "--json"])
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout[res.stdout.index("{"):])
    assert summary["episodes"] == 2
    return out


def test_data_info_reports_counts_stages_and_histograms(dataset):
    res = runner.invoke(app, ["data", "info", str(dataset), "--json"])
    assert res.exit_code == 0, res.output
    info = json.loads(res.stdout)
    assert info["episodes"] == 2 and info["frames"] > 2 and info["size_bytes"] > 0
    assert 0 < info["stages"]["contact_valid_rate"] <= 1
    assert info["stages"]["counts"]["replayed"] >= 2
    assert sum(info["histograms"]["distance_m"]["counts"]) == 2
    text = runner.invoke(app, ["data", "info", str(dataset), "--schema"])
    assert text.exit_code == 0 and "episodes" in text.stdout and "`tactile`" in text.stdout


def test_synth_refuses_an_existing_dataset_without_resume_and_bad_input(dataset, tmp_path):
    res = runner.invoke(app, ["synth", "--out", str(dataset), "--episodes", "2", "--preset", "tiny"])
    assert res.exit_code == 2 and "--resume" in res.output
    res = runner.invoke(app, ["synth", "--out", str(tmp_path / "x"), "--preset", "huge"])
    assert res.exit_code == 2 and "known" in res.output
    res = runner.invoke(app, ["data", "info", str(tmp_path)])
    assert res.exit_code == 2 and "no DexMove dataset" in res.output


@pytest.mark.render
def test_data_show_renders_a_png(dataset, tmp_path):
    out = tmp_path / "ep.png"
    res = runner.invoke(app, ["data", "show", str(dataset), "--episode", "1", "--out", str(out)])
    assert res.exit_code == 0, res.output
    import cv2

    img = cv2.imread(str(out))
    assert img is not None and img.shape[0] > 300 and img.std() > 5
    res = runner.invoke(app, ["data", "show", str(dataset), "--episode", "1", "--out", str(tmp_path / "x.gif")])
    assert res.exit_code == 2 and ".mp4" in res.output


def test_resume_continues_with_the_stored_settings(dataset, tmp_path):
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(dataset, copy)
    # other options than the dataset was made with: resume keeps the stored ones (tiny preset, seed 0)
    res = runner.invoke(app, ["synth", "--out", str(copy), "--episodes", "3", "--resume", "--seed", "7", "--json"])
    assert res.exit_code == 0, res.output
    assert "stored" in res.output or "made with" in res.output
    from dexmove.data.store import EpisodeStore

    st = EpisodeStore.open(copy)
    assert st.num_episodes == 3 and st.attrs["config"]["seed"] == 0

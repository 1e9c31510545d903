"""The suite report renders from a saved JSON with our numbers beside the paper's and comparisons computed
from them; Table 4's offline TaFo-Net error on a tiny checkpoint and dataset."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from dexmove.data.store import Episode, EpisodeStore
from dexmove.nets import build_net, preset, save_checkpoint
from dexmove_app.cli.main import app
from dexmove_app.evaluation.stats import wilson_interval
from dexmove_app.evaluation.suite_report import compare, render_markdown, write_report
from dexmove_app.evaluation.suite_tafo import add_field_noise, episode_object, tafo_noise_mse


def _cell(table, method, k, n, time_s=None, **labels):
    lo, hi = wilson_interval(k, n)
    return {"table": table, "method": method, **labels, "run_id": f"{method}-x", "success_rate": k / n,
            "success_ci95": [lo, hi], "successes": k, "n": n, "mean_time_s": time_s, "per_object": {}}


def _result():
    cells = []
    for f in ("A", "B"):
        for b in ("0-30", "30-60", "60-90"):
            cells.append(_cell("table1", "dexmove", 0, 30, friction=f, bin=b))  # far below the paper's 60-87 %
            cells.append(_cell("table1", "single_contact_push", 14, 30, friction=f, bin=b))  # ~47 %: consistent
    for b, t in (("5-15", 9.0), ("15-30", 11.0), ("30-45", 14.0)):
        cells.append(_cell("table2", "single_contact_push", 20, 30, time_s=t, bin=b))
    cells.append({"table": "table3", "method": "wrist_only", "object": "book", "unavailable": "no checkpoint", "n": 0})
    cells.append(_cell("table3", "dexmove", 30, 30, object="book"))
    for s in (0.0, 0.05, 0.1, 0.2, 0.4):
        cells.append(_cell("table4", "dexmove", 27, 30, sigma=s, object="book"))
    for cond, n in (("aruco", 27), ("markerless", 3), ("exact", 30)):
        cells.append(_cell("robustness", "dexmove", n, 30, study="pose_estimates", condition=cond, object="book"))
    runs = {"single_contact_push-x": {"spec": {}, "trials": [{"success": True, "time_s": v} for v in (8.0, 10.0)]}}
    return {"config": {"table": "all", "trials": 30, "seed": 0, "success_rule": "paper"},
            "tables": ["table1", "table2", "table3", "table4", "robustness"], "cells": cells, "runs": runs,
            "unavailable": {"wrist_only": "no checkpoint"},
            "tafonet_mse": {"available": False, "reason": "no TaFo-Net checkpoint given (--tafonet DIR)"},
            "timing": {"trials": 10, "wall_s": 1.0, "workers": 2, "trials_run_now": 10, "resumed_trials": 0,
                       "mean_trial_wall_s": 1.5, "mean_trial_sim_s": 12.0}}


def test_compare_uses_our_interval():
    c = _cell("t", "m", 14, 30)
    assert compare(c, 46.7) == "consistent"
    assert compare(c, 90.0) == "below" and compare(c, 5.0) == "above"
    assert compare(None, 50.0) is None and compare(c, None) is None
    assert compare({"unavailable": "x", "n": 0}, 50.0) is None


def test_report_states_numbers_and_disagreements():
    text = render_markdown(_result())
    # ours beside the paper's
    assert "| **dexmove** (sim) | 0.0 (0/30; 0-11)" in text and "| DexMove (paper) | 86.7 | 86.7 | 80.0" in text
    assert "| DyWA (paper) | 36.1 | 52.2 | 60.6 |" in text and "9.0 (20/30)" in text
    # generated, number-based statements
    assert "simulation is below the paper in 6: dexmove vs DexMove 0-30 deg Fric. A" in text
    assert "single_contact_push vs DyWA" in text and "Fric. B - Fric. A = +0.0 points" in text
    assert "time grows with distance (9.0 -> 11.0 -> 14.0 s" in text
    assert "markerless - aruco = -80.0 points (90.0 -> 10.0 %)" in text  # every tracker against the headline's
    assert "exact - aruco = +10.0 points (90.0 -> 100.0 %)" in text
    assert "**wrist_only not run**: no checkpoint" in text and "| **wrist_only** (sim) | n/a |" in text
    assert "Err-MSE unavailable: no TaFo-Net checkpoint given" in text
    assert "dexmove is ahead of every other method that ran" in text
    # the paper is cited by its title and sections, not by a file the reader does not have
    assert "DexMove: Tactile-Guided Non-Prehensile Manipulation with Dexterous Hands" in text
    assert "Sec. 5" in text and "shared/" not in text and ".txt" not in text


def test_no_ranking_claim_without_dexmove():
    result = _result()
    result["cells"] = [c for c in result["cells"] if not (c["table"] == "table3" and c["method"] == "dexmove")]
    result["cells"].append({"table": "table3", "method": "dexmove", "object": "book", "unavailable": "x", "n": 0})
    assert "ahead of" not in render_markdown(result)


def test_report_renders_from_saved_json(tmp_path):
    saved = tmp_path / "suite.json"
    saved.write_text(json.dumps(_result()))
    res = CliRunner().invoke(app, ["eval", "suite-report", str(saved), "--report", str(tmp_path / "rep")])
    assert res.exit_code == 0, res.output
    md = (tmp_path / "rep" / "report.md").read_text()
    assert md.startswith("# DexMove evaluation suite") and "![success_by_yaw](success_by_yaw.png)" in md
    for png in ("success_by_yaw.png", "time_by_distance.png", "success_by_noise.png"):
        assert (tmp_path / "rep" / png).read_bytes()[:4] == b"\x89PNG"
    assert json.loads((tmp_path / "rep" / "suite.json").read_text())["cells"] == _result()["cells"]
    (tmp_path / "bad.json").write_text("{\"cells\": []}")
    res = CliRunner().invoke(app, ["eval", "suite-report", str(tmp_path / "bad.json"), "--report", str(tmp_path)])
    assert res.exit_code == 2 and "not a suite result" in res.output


def test_write_report_without_plots(tmp_path):
    files = write_report(_result(), tmp_path, plots=False)
    assert set(files) == {"json", "report"} and "## Plots" not in (tmp_path / "report.md").read_text()


# ---------------------------------------------------------------------------------------- Table 4 MSE
def _store(path, episodes=12, frames=14):
    rng = np.random.default_rng(0)
    store = EpisodeStore.create(path)
    for e in range(episodes):
        tac = np.zeros((frames, 4, 33, 4), np.float32)
        tac[..., 3] = np.clip(rng.normal(0.3, 0.1, (frames, 4, 33)), 0, 1)
        tac[..., 2] = np.clip(rng.normal(0.2, 0.05, (frames, 4, 33)), 0, 1)
        pose = np.cumsum(rng.normal(0, 0.002, (frames, 3)), axis=0).astype(np.float32)
        arrays = {"tactile": tac, "obj_pose": pose, "in_contact": np.ones((frames, 4), bool),
                  "force": np.full((frames, 4), 0.001, np.float32), "target": np.array([0.1, 0.0, 0.3], np.float32),
                  "obj_init": pose[0], "unit_id": np.int64(e)}
        store.append(Episode("human_demo", arrays, {"object": "book" if e % 2 == 0 else "mouse"}))
    store.close()
    return path


@pytest.fixture(scope="module")
def tafo(tmp_path_factory):
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # the 2 shared cores: a second thread only waits
    yield from _tafo(tmp_path_factory)
    torch.set_num_threads(threads)


def _tafo(tmp_path_factory):
    torch.manual_seed(0)
    cfg = preset("tafonet", "small")
    root = tmp_path_factory.mktemp("tafo")
    ckpt = save_checkpoint(root / "ckpt", "tafonet", build_net("tafonet", cfg).eval(), cfg)
    yield ckpt, _store(root / "ds")


def test_tafo_mse_on_held_out_windows(tafo):
    ckpt, ds = tafo
    out = tafo_noise_mse(ckpt, [ds], ["book", "large can"], [0.0, 0.1, 0.4], seed=0, max_windows=16)
    assert out["available"] is True
    book = out["per_object"]["book"]
    # the last 10 % of 12 episodes (2) are held out; episode 10 is a book: 14 - 5 windows
    assert book["episodes"] == 1 and book["windows"] == 9
    assert [r["sigma"] for r in book["rows"]] == [0.0, 0.1, 0.4]
    assert all(np.isfinite(r["force_mse"]) and r["force_mse"] >= 0 for r in book["rows"])
    assert book["rows"][0]["field_mse"] != book["rows"][2]["field_mse"]  # the noise reaches the network
    assert "no held-out windows of 'large can'" in out["per_object"]["large can"]["reason"]
    again = tafo_noise_mse(ckpt, [ds], ["book"], [0.0, 0.1, 0.4], seed=0, max_windows=16)
    assert again["per_object"]["book"] == book  # deterministic


def test_tafo_mse_unavailable_reasons(tafo, tmp_path):
    ckpt, ds = tafo
    assert "no TaFo-Net checkpoint" in tafo_noise_mse(None, [ds], ["book"], [0.0])["reason"]
    assert "no dataset" in tafo_noise_mse(ckpt, [], ["book"], [0.0])["reason"]
    bad = tafo_noise_mse(tmp_path / "none", [ds], ["book"], [0.0])
    assert bad["available"] is False and "not a DexMove checkpoint" in bad["reason"]


def test_field_noise_matches_the_simulated_sensor():
    v = np.zeros((2, 4, 33, 4), np.float32)
    noisy = add_field_noise(v, 0.4, np.random.default_rng(0))
    assert noisy[..., :2].min() >= -1 and noisy[..., 2:].min() >= 0 and noisy.max() <= 1
    assert np.std(noisy[..., :2]) > 0.3 and np.array_equal(add_field_noise(v, 0.0, None), v)
    assert episode_object({"object": {"name": "Book"}}) == "book" and episode_object({"object": "mouse"}) == "mouse"
    assert episode_object({}) is None

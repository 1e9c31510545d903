"""``dexmove report``: tables and plots from eval results (JSON report or JSONL results file), exit codes."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from dexmove_app.cli.main import app, main
from dexmove_app.evaluation.stats import summarize, wilson_interval
from dexmove_app.reporting import eval_tables, load_trials, plot_series, plot_success_bars

PNG = b"\x89PNG\r\n\x1a\n"


def _trials(method="single_contact_push", n=24, seed=0):
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        obj = ["book", "large can", "mouse"][i % 3]
        dist, yaw = float(rng.uniform(0.05, 0.45)), float(rng.uniform(0, 90))
        ok = bool(yaw < 45 or obj == "book")
        out.append({"key": f"{obj}/{i}", "object": obj, "index": i, "method": method, "success": ok,
                    "time_s": round(5 + 20 * dist, 2), "distance_m": dist, "yaw_change_deg": yaw})
    return out


def _report_json(path, trials):
    doc = {"method": trials[0]["method"], "friction": "A", "seed": 0, "success_rule": "paper", **summarize(trials),
           "trials": trials}
    path.write_text(json.dumps(doc))
    return path


def test_tables_match_the_trials():
    trials = _trials()
    t = eval_tables(trials)
    m = "single_contact_push"
    book = t.per_object[m]["book"]
    assert book["n"] == 8 and book["successes"] == 8 and book["success_ci95"] == [
        round(v, 4) for v in wilson_interval(8, 8)]
    bins = t.by_yaw[m]
    assert list(bins) == ["0-30 deg", "30-60 deg", "60-90 deg"]
    assert sum(c["n"] for c in bins.values()) == len(trials)
    low = [x for x in trials if x["yaw_change_deg"] < 30]
    assert bins["0-30 deg"]["successes"] == len(low)  # every trial under 45 deg succeeds
    dist = t.by_distance[m]
    assert list(dist) == ["0-15 cm", "15-30 cm", "30-45 cm"]
    near = [x["time_s"] for x in trials if x["success"] and x["distance_m"] < 0.15]
    assert dist["0-15 cm"]["mean_time_s"] == pytest.approx(np.mean(near), abs=1e-3)
    assert dist["0-15 cm"]["mean_time_s"] < dist["30-45 cm"]["mean_time_s"]  # time grows with distance


def test_cli_writes_plots_markdown_and_json(tmp_path):
    src = _report_json(tmp_path / "results.json", _trials())
    result = CliRunner().invoke(app, ["report", str(src), "--out", str(tmp_path / "rep"), "--json"])
    assert result.exit_code == 0, result.output
    out = json.loads(result.stdout)
    names = sorted(p.split("/")[-1] for p in out["files"])
    assert names == ["report.md", "success_by_yaw.png", "success_per_object.png", "tables.json", "time_by_distance.png"]
    for f in out["files"]:
        if f.endswith(".png"):
            data = open(f, "rb").read()
            assert data.startswith(PNG) and len(data) > 5000
    md = (tmp_path / "rep" / "report.md").read_text()
    assert "| book | 100% [68, 100] (8/8) |" in md
    assert "0-30 deg" in md and "30-45 cm" in md and "![success_by_yaw](success_by_yaw.png)" in md
    assert json.loads((tmp_path / "rep" / "tables.json").read_text())["per_object"] == out["tables"]["per_object"]


def test_jsonl_results_with_two_methods_and_svg(tmp_path):
    lines = [json.dumps({"kind": "header", "config": {"method": "x", "seed": 3}})]
    lines += [json.dumps({"kind": "trial", **t}) for t in _trials("a", 9) + _trials("b", 9, seed=1)]
    src = tmp_path / "r.jsonl"
    src.write_text("\n".join(lines) + "\n")
    meta, trials = load_trials(src)
    assert meta["seed"] == 3 and len(trials) == 18
    assert main(["report", str(src), "--out", str(tmp_path / "o"), "--format", "svg"]) == 0
    svg = (tmp_path / "o" / "success_by_yaw.svg").read_text()
    assert svg.lstrip().startswith("<?xml") and "<svg" in svg
    md = (tmp_path / "o" / "report.md").read_text()
    assert "| object | a | b |" in md


def test_bad_input_exits_2(tmp_path, capsys):
    assert main(["report", str(tmp_path / "none.json"), "--out", str(tmp_path / "o")]) == 2
    assert "no such file" in capsys.readouterr().err
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"method": "m", "success_rate": 0.5}))
    assert main(["report", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "no 'trials' list" in capsys.readouterr().err
    t = _trials()[:2]
    del t[1]["yaw_change_deg"]
    _report_json(bad, t)
    assert main(["report", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "lacks yaw_change_deg" in capsys.readouterr().err
    torn = tmp_path / "torn.jsonl"
    torn.write_text('{"kind": "header", "config": {}}\n{"kind": "trial", "obj')
    assert main(["report", str(torn), "--out", str(tmp_path / "o")]) == 2
    assert "line 2: not JSON" in capsys.readouterr().err
    good = _report_json(tmp_path / "g.json", _trials())
    assert main(["report", str(good), "--out", str(tmp_path / "o"), "--format", "bmp"]) == 2
    assert "--format" in capsys.readouterr().err
    assert main(["report", str(good)]) == 2  # --out is required


def test_plot_primitives_for_other_tables(tmp_path):
    """The suite's tables use the same primitives: grouped success bars and series (success against noise)."""
    cell = {"success_rate": 0.5, "success_ci95": [0.2, 0.8], "n": 10}
    p = plot_success_bars({"dexmove": {"A": cell, "B": cell}, "replay": {"A": cell}}, tmp_path / "t1.png", "Table 1")
    assert p.read_bytes().startswith(PNG)
    p = plot_series([0, 0.05, 0.1], {"book": [0.9, 0.8, None]}, tmp_path / "t4.pdf", "sigma", "success")
    assert p.read_bytes().startswith(b"%PDF")
    with pytest.raises(ValueError, match="2 values for 3"):
        plot_series([0, 1, 2], {"x": [1, 2]}, tmp_path / "bad.png", "x", "y")

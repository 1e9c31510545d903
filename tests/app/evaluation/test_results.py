"""The resumable JSONL results file."""

from __future__ import annotations

import json

import pytest

from dexmove_app.evaluation import ResultsFile
from hardware.errors import ConfigError

CFG = {"method": "m", "seed": 1, "objects": ("book",)}


def test_append_and_resume(tmp_path):
    path = tmp_path / "sub" / "r.jsonl"
    rf = ResultsFile.open(path, CFG)
    assert rf.done == {}
    rf.append({"key": "book/0", "success": True})
    rf.append({"key": "book/1", "success": False})
    again = ResultsFile.open(path, CFG)
    assert sorted(again.done) == ["book/0", "book/1"] and again.done["book/0"]["success"] is True
    lines = path.read_text().splitlines()
    assert json.loads(lines[0]) == {"kind": "header", "config": {"method": "m", "seed": 1, "objects": ["book"]}}


def test_torn_last_line_is_dropped(tmp_path):
    path = tmp_path / "r.jsonl"
    rf = ResultsFile.open(path, CFG)
    rf.append({"key": "book/0", "success": True})
    with path.open("a") as f:
        f.write('{"kind": "trial", "key": "book/1", "succ')  # the process died here
    again = ResultsFile.open(path, CFG)
    assert list(again.done) == ["book/0"]
    again.append({"key": "book/1", "success": False})
    assert sorted(ResultsFile.open(path, CFG).done) == ["book/0", "book/1"]


def test_other_configuration_is_refused(tmp_path):
    path = tmp_path / "r.jsonl"
    ResultsFile.open(path, CFG)
    with pytest.raises(ConfigError, match=r"another evaluation \(seed: file 1, now 2\)"):
        ResultsFile.open(path, {**CFG, "seed": 2})
    path.write_text("not json\n")
    with pytest.raises(ConfigError, match="line 1: not JSON"):
        ResultsFile.open(path, CFG)

"""The parse benchmark's command set and its scoring (the accuracy figure itself is `dexmove bench parse`)."""

from __future__ import annotations

import pytest

from hardware.errors import ConfigError
from tasks.parse_bench import COMMANDS_FILE, load_commands, run_parse_bench

SMALL = """\
tolerance: {pos_m: 0.02, yaw_deg: 5.0}
commands:
  - {scene: default, text: "push the book 10 cm forward", goals: [[book, -0.05, -0.22, 0]]}
  - {scene: default, text: "push the book 10 cm forward", goals: [[book, -0.02, -0.22, 0]]}
  - {scene: default, text: "move the can to region 1", error: clarify, candidates: [large can, small can]}
  - {scene: default, text: "move the can to region 1", error: clarify, candidates: [large can]}
  - {scene: workshop, text: "rotate the red book by 90 degrees", goals: [[red book, -0.25, -0.22, 90]]}
  - {scene: workshop, text: "rotate the red book by 90 degrees", goals: [[blue book, -0.25, -0.22, 90]]}
"""


def test_shipped_command_set_covers_the_issue():
    commands, tol = load_commands(COMMANDS_FILE)
    assert len(commands) >= 80 and tol == {"pos_m": 0.02, "yaw_deg": 5.0}
    assert len({c["scene"] for c in commands}) >= 2
    kinds = {c["kind"] for c in commands}
    assert {"region", "relative", "displacement", "rotation", "facing", "handover", "put_back", "sorting",
            "fuzzy", "clarify", "attribute", "pronoun", "sequence"} <= kinds


def test_scoring_counts_right_and_wrong(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text(SMALL)
    res = run_parse_bench(path)
    assert res["n"] == 6 and res["correct"] == 3 and res["accuracy"] == pytest.approx(0.5)
    whys = [f["why"] for f in res["failures"]]
    assert "off by 3.0 cm" in whys[0]
    assert "candidates ['large can', 'small can'], expected ['large can']" in whys[1]
    assert "object 'red book', expected 'blue book'" in whys[2]


def test_malformed_command_files_are_config_errors(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("commands:\n  - {scene: default, text: x}\n")
    with pytest.raises(ConfigError, match=r"commands\[0\]: needs text, scene and exactly one of goals, error"):
        load_commands(path)

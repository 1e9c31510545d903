"""Layout files: the documented forms, and bad files rejected with the line and a clear message (exit 2)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from typer.testing import CliRunner

from dexmove_app.cli.main import app
from hardware.errors import ConfigError
from tasks import LayoutError, load_layout, load_layout_text

DESK_TIDY = Path(__file__).resolve().parents[2] / "tasks" / "data" / "desk_tidy.yaml"

GOOD = """\
scene: default
targets:
  keyboard: [0.05, 0.0, 0]
  computer mouse: {pose: [0.05, 0.25, 0]}
  book: {region: region 1, yaw: 90}
"""


def test_the_three_target_forms_and_aliases():
    lay = load_layout_text(GOOD)
    assert list(lay.targets) == ["keyboard", "mouse", "book"]  # alias -> name, file order kept
    assert lay.targets["mouse"].y == pytest.approx(0.25)
    book = lay.targets["book"]
    assert lay.scene.region("region 1").contains(book.xy) and book.yaw == pytest.approx(math.pi / 2)


def test_shipped_tidy_layout_and_relative_scene_path(tmp_path):
    lay = load_layout(DESK_TIDY)
    assert set(lay.targets) == set(lay.scene.object_names)  # all six objects
    (tmp_path / "scenes").mkdir()
    scene_text = (Path(__file__).resolve().parents[2] / "hardware/scene/data/workshop.yaml").read_text()
    (tmp_path / "scenes" / "bench.yaml").write_text(scene_text)
    (tmp_path / "l.yaml").write_text("scene: scenes/bench.yaml\ntargets:\n  mug: [0.0, 0.0, 0]\n")
    assert load_layout(tmp_path / "l.yaml").scene.name == "workshop"


def test_inline_scene():
    text = """\
scene:
  name: tiny
  table: {size: [1.0, 0.8]}
  objects:
    - {name: block, shape: box, size: [0.05, 0.05, 0.05], mass: 0.1, pose: [0, 0, 0]}
targets:
  block: [0.1, 0.1, 45]
"""
    assert load_layout_text(text).targets["block"].x == pytest.approx(0.1)


@pytest.mark.parametrize("text, messages", [
    ("scene: default\ntargets:\n  piano: [0, 0, 0]\n",
     ["<string>:3: targets.piano: unknown object: no object named 'piano'", "known: 'lego'"]),
    ("scene: default\ntargets:\n  book: [0.48, 0.0, 0]\n",
     ["<string>:3: targets.book: target (0.48, 0.0) m puts 'book' off the table"]),
    ("scene: default\ntargets:\n  book: [0.05, 0.0, 0]\n",
     ["'book' and 'keyboard' (which stays where it is) would be on one spot"]),
    ("scene: default\ntargets:\n  small can: [0.3, 0.1, 0]\n  large can: [0.31, 0.1, 0]\n",
     ["'large can' and 'small can' would be on one spot"]),
    ("scene: default\ntargets:\n  book: [0.1, 0.2\n", ["YAML syntax error"]),
    ("scene: default\ntargets:\n  book: {region: region 9}\n", ["no region named 'region 9'"]),
    ("scene: default\ntargets:\n  book: [0.1, 'x', 0]\n", ["targets.book", "expected a number"]),
    ("scene: nowhere.yaml\ntargets:\n  book: [0, 0, 0]\n", ["not a built-in scene"]),
    ("targets:\n  book: [0, 0, 0]\n", ["scene: Field required"]),
    ("- just\n- a list\n", ["expected a mapping with keys scene, targets"]),
])
def test_bad_layouts_are_rejected(text, messages):
    with pytest.raises(LayoutError) as info:
        load_layout_text(text)
    assert isinstance(info.value, ConfigError)
    for m in messages:
        assert m in str(info.value), str(info.value)


def test_bad_layout_exits_2_and_good_plan_exits_0(tmp_path):
    runner = CliRunner()
    bad = tmp_path / "bad.yaml"
    bad.write_text("scene: default\ntargets:\n  piano: [0, 0, 0]\n")
    result = runner.invoke(app, ["tidy", str(bad), "--json"])
    assert result.exit_code == 2 and "unknown object" in result.output
    result = runner.invoke(app, ["tidy", str(tmp_path / "missing.yaml")])
    assert result.exit_code == 2 and "file not found" in result.output
    result = runner.invoke(app, ["tidy", str(DESK_TIDY), "--plan-only"])
    assert result.exit_code == 0 and ". park " in result.output  # the layout has a cycle: something is parked


@pytest.mark.parametrize("text, messages", [
    ("scene: default\ntargets:\n  book: [0.38, 0.28, 0]\n  book: [0.1, 0.2, 0]\n",
     ["<string>:4: targets.book: duplicate key 'book' (first given on line 3)"]),
    ("scene: default\nscene: workshop\ntargets:\n  book: [0.1, 0.2, 0]\n",
     ["<string>:2: scene: duplicate key 'scene' (first given on line 1)"]),
    ("scene: default\ntargets:\n  book: [0.38, 0.28, 1e300]\n",
     ["<string>:3: targets.book.pose.2: must be in -3600 .. 3600 deg", "1e+300"]),
    ("scene: default\ntargets:\n  book: {region: region 1, yaw: 1.0e20}\n",
     ["<string>:3: targets.book.yaw: must be in -3600 .. 3600 deg"]),
    ("scene: default\ntargets:\n  book: [1.0e308, 0, 0]\n", ["targets.book.pose.0: must be in -10 .. 10 m"]),
])
def test_hostile_layouts_are_refused_with_the_line(text, messages):
    with pytest.raises(LayoutError) as info:
        load_layout_text(text)
    for m in messages:
        assert m in str(info.value), str(info.value)


def test_inline_scene_problems_carry_the_layout_files_lines():
    text = ("scene:\n  name: tiny\n  table: {size: [1.0, 0.8]}\n  objects:\n"
            "    - {name: block, shape: box, size: [0.05, 0.05, 0.05], mass: 1.0e-300, pose: [0, 0, 0]}\n"
            "targets:\n  block: [0.1, 0.1, 45]\n")
    with pytest.raises(LayoutError) as info:
        load_layout_text(text, "lay.yaml")
    assert "lay.yaml:5: objects[0] (block).mass: must be in 0.001 .. 100 kg" in str(info.value)


def test_duplicate_layout_key_exits_2(tmp_path):
    bad = tmp_path / "dup.yaml"
    bad.write_text("scene: default\ntargets:\n  book: [0.38, 0.28, 0]\n  book: [0.1, 0.2, 0]\n")
    result = CliRunner().invoke(app, ["tidy", str(bad), "--plan-only"])
    assert result.exit_code == 2 and "duplicate key 'book'" in result.output

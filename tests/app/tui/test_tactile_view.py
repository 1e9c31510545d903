"""The tactile panel: per finger G as a bar, the shear as an arrow and a bar."""

from __future__ import annotations

import math

import numpy as np

from dexmove_app.tui.tactile_view import bar, render_tactile, shear_arrow, summarize_tactile
from hardware.types import TactileFrame, TactileReading


def _reading(depth_m=0.0, shear_dir=(0.0, 0.0), shear_mag=0.0, loaded=33, force=math.nan):
    field = np.zeros((33, 4))
    field[:loaded, 0:2] = shear_dir
    field[:loaded, 2] = shear_mag
    field[:, 3] = depth_m / 0.003
    return TactileReading(field, depth_m, force, depth_m > 0, np.full(3, np.nan), np.ones(33, dtype=bool))


def test_summary_averages_shear_over_loaded_markers():
    frame = TactileFrame(1.0, (_reading(0.0015, (0.0, 1.0), 0.5, loaded=10, force=2.0), _reading(),
                               _reading(0.003, (1.0, 0.0), 0.2), _reading()))
    touches = summarize_tactile(frame)
    assert [t.finger for t in touches] == ["index", "middle", "ring", "thumb"]
    index, middle, ring, _ = touches
    assert index.in_contact and not middle.in_contact
    assert np.allclose(index.shear, (0.0, 0.5)) and index.shear_magnitude == 0.5  # only the 10 loaded markers
    assert np.allclose(ring.shear, (0.2, 0.0))
    assert middle.shear == (0.0, 0.0) and middle.depth_m == 0.0
    assert index.normal_force_n == 2.0 and math.isnan(ring.normal_force_n)


def test_bar_and_arrow():
    assert bar(0.0, 8) == " " * 8
    assert bar(1.0, 8) == "█" * 8
    assert bar(0.5, 8) == "████    "
    assert bar(2.0, 4) == "████" and bar(float("nan"), 4) == "    "
    assert len(bar(0.33, 10)) == 10
    assert shear_arrow((1.0, 0.0)) == "→" and shear_arrow((0.0, 1.0)) == "↑"
    assert shear_arrow((-1.0, -1.0)) == "↙" and shear_arrow((0.001, 0.0)) == "·"


def test_render_lists_every_finger_with_force_or_depth():
    frame = TactileFrame(0.0, (_reading(0.0015, (0.0, 1.0), 0.5, force=2.0), _reading(), _reading(0.003), _reading()))
    text = render_tactile(summarize_tactile(frame), width=50).plain.splitlines()
    assert len(text) == 4
    assert text[0].startswith("index") and "2.0 N" in text[0] and "↑" in text[0]
    assert "3.0mm" in text[2]  # no force estimate: the indentation depth is shown
    assert "·" in text[1]

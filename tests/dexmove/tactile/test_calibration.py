"""Depth lookup table: calibration from sphere presses recovers the renderer's table; the JSON format."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dexmove.tactile import DepthLUT, calibrate_from_dir, write_calibration_set
from hardware.errors import ConfigError


@pytest.fixture(scope="module")
def calib_dir(tmp_path_factory, renderer):
    d = tmp_path_factory.mktemp("calib")
    return write_calibration_set(renderer, d, np.linspace(0.15e-3, 2.0e-3, 16), num_reference=4, seed=2)


def test_calibration_recovers_the_known_table(calib_dir, renderer):
    lut = calibrate_from_dir(calib_dir)
    d = np.linspace(0.1e-3, 1.9e-3, 40)
    err = lut(renderer.true_relative_difference(d)) - d
    assert np.abs(err).max() <= 0.07e-3
    assert np.sqrt(np.mean(err ** 2)) <= 0.04e-3
    assert lut.depth_m[-1] >= 1.8e-3 and lut.indenter_diameter_m == pytest.approx(0.002)


def test_table_round_trips_through_json(tmp_path, true_lut):
    path = true_lut.save(tmp_path / "lut.json")
    back = DepthLUT.load(path)
    x = np.linspace(0, 1.5, 30)
    np.testing.assert_allclose(back(x), true_lut(x), atol=1e-8)
    data = json.loads(path.read_text())
    assert data["format"] == "dexmove-tactile-lut" and "depth_mm" in data


@pytest.mark.parametrize("content, match", [
    ("{", "not valid JSON"),
    ('{"format": "other"}', "field 'format'"),
    ('{"format": "dexmove-tactile-lut", "version": 1, "relative_difference": [0, 1], "depth_mm": "x"}',
     "'depth_mm' must be a list"),
    ('{"format": "dexmove-tactile-lut", "version": 1, "relative_difference": [0, 0], "depth_mm": [0, 1]}',
     "strictly increasing"),
])
def test_bad_table_files_name_the_problem(tmp_path, content, match):
    p = tmp_path / "lut.json"
    p.write_text(content)
    with pytest.raises(ConfigError, match=match):
        DepthLUT.load(p)


def test_missing_table_says_how_to_make_one(tmp_path):
    with pytest.raises(ConfigError, match="dexmove tactile calibrate"):
        DepthLUT.load(tmp_path / "none.json")


def test_calibration_input_errors(tmp_path, calib_dir):
    with pytest.raises(ConfigError, match="no presses.json"):
        calibrate_from_dir(tmp_path)
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "presses.json").write_text(json.dumps({"presses": [{"image": "a.png"}]}))
    (bad / "reference_00.png").write_bytes((calib_dir / "reference_00.png").read_bytes())
    with pytest.raises(ConfigError, match=r"presses\[0\] needs 'image' and a numeric 'depth_mm'"):
        calibrate_from_dir(bad)

"""Fuzz the file loaders (scene, layout, hardware config) with seeded mutations of valid files: each answer is
a valid result or a ConfigError (exit 2 through the CLI for a sample), never another exception, within 2 s."""

from __future__ import annotations

import math

import pytest
from typer.testing import CliRunner

from dexmove_app.cli.main import app
from hardware.drivers.config import EXAMPLE_CONFIG, HardwareConfig, load_hardware_config_text
from hardware.errors import ConfigError
from hardware.scene import Scene, load_scene_text
from hardware.scene.loader import DATA_DIR, default_scene_path
from hardware.scene.ranges import MASS_RANGE_KG
from tasks import Layout, load_layout_text

from .mutations import MAX_SECONDS, mutants, timed

runner = CliRunner()
N_CASES = 250
CLI_SAMPLE = 8

LAYOUT = """\
scene: default
targets:
  keyboard: [0.05, 0.0, 0]
  computer mouse: {pose: [0.05, 0.25, 0]}
  book: {region: region 1, yaw: 90}
"""
INLINE_LAYOUT = """\
scene:
  name: tiny
  table: {size: [1.0, 0.8], friction: 0.5}
  objects:
    - {name: block, shape: box, size: [0.05, 0.05, 0.05], mass: 0.1, pose: [0, 0, 0]}
    - {name: can, shape: cylinder, size: [0.03, 0.1], mass: 0.2, pose: [0.3, 0.2, 0]}
  regions:
    - {name: tray, center: [0.3, -0.2], size: [0.2, 0.2]}
targets:
  block: [0.1, 0.1, 45]
  can: {region: tray}
"""


def _check(cases, load, valid_type):
    """Run every case; return (results, refusals). Fail on any other exception or a slow answer."""
    results = refusals = 0
    for i, text in cases:
        result, error, seconds = timed(lambda t=text: load(t))
        assert seconds < MAX_SECONDS, f"case {i} took {seconds:.1f} s:\n{text[:500]}"
        if error is not None:
            assert isinstance(error, ConfigError), f"case {i}: {type(error).__name__}: {error}\n{text[:500]}"
            assert str(error)
            refusals += 1
        else:
            assert isinstance(result, valid_type), f"case {i}: {result!r}"
            results += 1
    return results, refusals


def test_fuzz_scene_files():
    base = default_scene_path().read_text()

    def load(text):
        scene = load_scene_text(text, "fuzz.yaml", base_dir=DATA_DIR)
        for obj in scene.objects:  # a scene that loads is physically sensible
            assert MASS_RANGE_KG[0] <= obj.mass <= MASS_RANGE_KG[1] and math.isfinite(obj.pose2d.yaw)
        return scene

    ok, refused = _check(mutants(base, N_CASES, seed=1), load, Scene)
    assert refused > N_CASES // 2 and ok > 0  # the mutations hit, and some keep the scene valid


def test_fuzz_layout_files():
    cases = list(mutants(LAYOUT, N_CASES // 2, seed=2)) + list(mutants(INLINE_LAYOUT, N_CASES // 2, seed=3))
    ok, refused = _check(cases, lambda t: load_layout_text(t, "fuzz.yaml"), Layout)
    assert refused > N_CASES // 3 and ok > 0


def test_fuzz_hardware_configs():
    base = EXAMPLE_CONFIG.read_text()

    def load(text):
        cfg = load_hardware_config_text(text, "fuzz.yaml", base_dir=EXAMPLE_CONFIG.parent)
        s = cfg.safety
        assert all(math.isfinite(v) for v in (*s.workspace_lower_m, *s.workspace_upper_m, s.max_wrist_speed_m_s))
        return cfg

    ok, refused = _check(mutants(base, N_CASES, seed=4), load, HardwareConfig)
    assert refused > N_CASES // 2 and ok > 0


@pytest.mark.parametrize("kind", ["scene", "layout", "config"])
def test_fuzz_through_the_cli_exits_0_or_2_without_a_traceback(tmp_path, kind):
    base = {"scene": default_scene_path().read_text(), "layout": LAYOUT, "config": EXAMPLE_CONFIG.read_text()}[kind]
    folder = {"scene": DATA_DIR, "layout": tmp_path, "config": EXAMPLE_CONFIG.parent}[kind]
    codes = set()
    for i, text in mutants(base, CLI_SAMPLE, seed=10 + len(kind)):
        path = tmp_path / f"fuzz_{kind}_{i}.yaml"
        path.write_text(text)
        if kind == "scene":  # mesh paths are relative to the scene's folder: link the shipped meshes in
            if not (tmp_path / "meshes").exists():
                (tmp_path / "meshes").symlink_to(folder / "meshes")
            args = ["parse", "move the book to region 1", "--scene", str(path)]
        elif kind == "layout":
            args = ["tidy", str(path), "--plan-only"]
        else:
            (tmp_path / "calib").exists() or (tmp_path / "calib").symlink_to(folder / "calib")
            (tmp_path / "tactile.yaml").exists() or (tmp_path / "tactile.yaml").symlink_to(folder / "tactile.yaml")
            args = ["hw", "check", str(path)]
        res, error, seconds = timed(lambda a=args: runner.invoke(app, a))
        assert error is None and seconds < MAX_SECONDS * 2
        assert res.exception is None or isinstance(res.exception, SystemExit), (i, text[:300], res.exception)
        allowed = {0, 1, 2} if kind == "config" else {0, 2}  # hw check: 1 = a device would not build
        assert res.exit_code in allowed, (res.exit_code, res.output)
        codes.add(res.exit_code)
    assert 2 in codes

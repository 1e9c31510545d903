"""``dexmove hw``: configuration check, emergency stop latch, and the hardware rig mode of build_rig."""

from __future__ import annotations

import pytest

from dexmove_app.cli.main import main
from dexmove_app.rig import build_rig
from hardware.drivers.check import check_hardware
from hardware.drivers.config import EXAMPLE_CONFIG, HardwareConfigError, load_hardware_config
from hardware.drivers.standins.franky import make_franky
from hardware.errors import ConfigError
from hardware.safety import read_estop


def test_check_validates_the_example(capsys):
    assert main(["hw", "check", str(EXAMPLE_CONFIG), "--json"]) == 0
    out = capsys.readouterr().out
    assert '"role": "hand"' in out and '"ok": true' in out


def test_check_says_which_vendor_libraries_are_not_installed(monkeypatch, capsys):
    from hardware.drivers import check

    monkeypatch.setattr(check, "library_installed", lambda module: module not in ("franky", "pyrealsense2"))
    results = {r.name: r for r in check_hardware(load_hardware_config(EXAMPLE_CONFIG))}
    assert not results["arm"].installed and "'franky' is not installed" in results["arm"].detail
    assert "pip install 'dexmove[hardware]'" in results["elbow"].detail and not results["elbow"].installed
    assert results["hand"].installed and results["tracker"].installed
    assert main(["hw", "check", str(EXAMPLE_CONFIG)]) == 0  # the configuration itself is valid
    table = " ".join(capsys.readouterr().out.split())
    assert "not installed" in table and "arm arm franka_fr3 yes" not in table


def test_library_lookup_does_not_import():
    import sys

    from hardware.drivers.check import library_installed

    assert library_installed("json") and library_installed(None)
    assert not library_installed("no_such_vendor_library_xyz")
    assert "no_such_vendor_library_xyz" not in sys.modules


def test_check_bad_file_exits_2_with_file_and_line(tmp_path, capsys):
    bad = tmp_path / "rig.yaml"
    bad.write_text(EXAMPLE_CONFIG.read_text().replace("relative_dynamics_factor: 0.1", "relative_dynamics_factor: 3"))
    assert main(["hw", "check", str(bad)]) == 2
    err = capsys.readouterr().err
    assert f"{bad}:10: arm.relative_dynamics_factor: must be <= 1.0 (got 3)" in " ".join(err.split())


def test_connect_reports_each_device_separately():
    cfg = load_hardware_config(EXAMPLE_CONFIG)
    results = {r.name: r for r in check_hardware(cfg, connect=True, modules={"franky": make_franky()})}
    assert results["arm"].ok and "wrist at" in results["arm"].detail
    assert not results["hand"].ok and "can0" in results["hand"].detail
    assert not results["elbow"].ok


def test_stop_status_clear(tmp_path, capsys):
    latch = tmp_path / "estop.json"
    assert main(["hw", "status", "--estop-file", str(latch)]) == 0
    assert main(["hw", "stop", "--estop-file", str(latch), "--reason", "hand too hot"]) == 0
    assert read_estop(latch)["reason"] == "hand too hot"
    assert main(["hw", "status", "--estop-file", str(latch)]) == 1
    assert main(["hw", "clear", "--estop-file", str(latch)]) == 0
    assert read_estop(latch) is None
    assert "emergency stop cleared" in capsys.readouterr().out


def test_build_rig_hardware_mode():
    with pytest.raises(ConfigError, match="needs a hardware config file"):
        build_rig("hardware")
    with pytest.raises(HardwareConfigError, match="file not found"):
        build_rig("hardware", hardware_config="missing.yaml")
    rig = build_rig("hardware", hardware_config=EXAMPLE_CONFIG)
    assert rig.mode == "hardware" and set(rig.cameras) == {"elbow", "left", "right"}
    assert not rig.arm.is_connected

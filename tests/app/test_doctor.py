"""``dexmove doctor`` and :mod:`dexmove_app.doctor`."""

from __future__ import annotations

import copy
import json
from typing import Any

import pytest
from typer.testing import CliRunner

from dexmove_app import __version__, doctor
from dexmove_app.cli import doctor as doctor_cli
from dexmove_app.cli.main import app

runner = CliRunner()

TOP_KEYS = {
    "dexmove",
    "python",
    "packages",
    "plugins",
    "torch",
    "rendering",
    "display",
    "optional",
    "missing_required",
    "ok",
}
REQUIRED = {
    "dexmove",
    "numpy",
    "mujoco",
    "torch",
    "open3d",
    "opencv",
    "pydantic",
    "typer",
    "textual",
    "python-can",
    "transformers",
}
OPTIONAL = {"pyrealsense2", "franky", "can", "cv2.aruco", "ray", "pyarrow"}


@pytest.fixture(scope="module")
def json_run() -> tuple[int, dict[str, Any]]:
    """One real ``dexmove doctor --json`` (a few seconds: imports and two subprocess probes)."""
    result = CliRunner().invoke(app, ["doctor", "--json"])
    return result.exit_code, json.loads(result.stdout)


def test_doctor_json_has_the_documented_keys(json_run: tuple[int, dict[str, Any]]) -> None:
    code, report = json_run
    assert set(report) == TOP_KEYS
    assert report["dexmove"] == __version__
    assert set(report["packages"]) == REQUIRED
    assert set(report["optional"]) == OPTIONAL
    assert set(report["plugins"]) == {"skills", "parsers"}
    assert set(report["rendering"]["backends"]) >= {"egl", "osmesa"}
    assert isinstance(report["torch"]["cuda_available"], bool)
    assert isinstance(report["display"]["available"], bool)
    # exit 1 exactly when a required package is missing
    assert report["ok"] == (report["missing_required"] == [])
    assert code == (0 if report["ok"] else 1)


def test_doctor_json_reports_this_environment(json_run: tuple[int, dict[str, Any]]) -> None:
    _, report = json_run
    for name in ("dexmove", "numpy", "typer", "pydantic"):  # the test run itself imports these
        assert report["packages"][name]["available"], report["packages"][name]
        assert report["packages"][name]["version"]
    rendering = report["rendering"]
    # conftest sets MUJOCO_GL (default egl), so that is what DexMove uses
    assert rendering["source"] == "MUJOCO_GL"
    assert rendering["selected"] == doctor.os.environ["MUJOCO_GL"]
    for probe in rendering["backends"].values():
        assert set(probe) == {"ok", "renderer", "error", "seconds"}
        assert probe["ok"] == (probe["error"] is None)
    for status in report["optional"].values():
        assert (status["install"] is None) == status["available"]


def _fake_report(missing: list[str]) -> dict[str, Any]:
    base = {
        "dexmove": __version__,
        "python": {"version": "3.11.7", "executable": "/venv/bin/python", "platform": "Linux"},
        "packages": {
            name: {
                "import": name,
                "available": name not in missing,
                "version": "1.0",
                "error": "ImportError: libusb-1.0.so.0: cannot open shared object file"
                if name in missing
                else None,
            }
            for name in sorted(REQUIRED)
        },
        "torch": {"cuda_available": False, "cuda_version": None, "device_count": 0, "devices": []},
        "rendering": {
            "backends": {
                "egl": {"ok": False, "renderer": None, "error": "EGL_NOT_INITIALIZED", "seconds": 0.5},
                "osmesa": {"ok": True, "renderer": "llvmpipe", "error": None, "seconds": 0.5},
            },
            "selected": "osmesa",
            "source": "probe",
        },
        "display": {"available": False, "DISPLAY": None, "WAYLAND_DISPLAY": None},
        "optional": {
            "pyrealsense2": {
                "purpose": "RealSense cameras",
                "available": False,
                "version": None,
                "install": doctor.HARDWARE_HINT,
            },
            "ray": {"purpose": "parallel workers", "available": True, "version": "2.40.0", "install": None},
        },
        "missing_required": missing,
        "ok": not missing,
    }
    return copy.deepcopy(base)


def test_doctor_tables_show_backends_hints_and_verdict(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(doctor_cli, "collect_report", lambda: _fake_report([]))
    result = runner.invoke(app, ["doctor"], env={"COLUMNS": "200"})
    assert result.exit_code == 0, result.output
    out = result.stdout
    assert "MUJOCO_GL=egl" in out and "EGL_NOT_INITIALIZED" in out
    assert "DexMove uses" in out and "osmesa" in out
    assert "pip install 'dexmove[hardware]'" in out  # brackets are not eaten as rich markup
    assert "All required packages import." in out


def test_doctor_exits_1_when_a_required_package_is_missing(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(doctor_cli, "collect_report", lambda: _fake_report(["open3d"]))
    result = runner.invoke(app, ["doctor"], env={"COLUMNS": "200"})
    assert result.exit_code == 1
    assert "libusb-1.0.so.0" in result.stdout
    assert "Missing or broken required packages: open3d" in result.stdout
    as_json = runner.invoke(app, ["doctor", "--json"])
    assert as_json.exit_code == 1
    assert json.loads(as_json.stdout)["missing_required"] == ["open3d"]


def test_select_render_backend() -> None:
    probes = {"egl": {"ok": False}, "osmesa": {"ok": True}}
    assert doctor.select_render_backend(probes, env={}) == ("osmesa", "probe")
    assert doctor.select_render_backend({"egl": {"ok": True}, "osmesa": {"ok": True}}, env={}) == (
        "egl",
        "probe",
    )
    assert doctor.select_render_backend(probes, env={"MUJOCO_GL": "EGL"}) == ("egl", "MUJOCO_GL")
    assert doctor.select_render_backend({"egl": {"ok": False}, "osmesa": {"ok": False}}, env={}) == (
        None,
        None,
    )


def test_probe_of_an_invalid_backend_fails_with_the_reason() -> None:
    probe = doctor.probe_render_backend("no-such-backend")
    assert probe["ok"] is False
    assert "MUJOCO_GL" in probe["error"]  # mujoco: "invalid value for environment variable MUJOCO_GL"


@pytest.mark.render
def test_probe_of_the_configured_backend_works() -> None:
    probe = doctor.probe_render_backend(doctor.os.environ["MUJOCO_GL"])
    assert probe["ok"] is True, probe
    assert probe["error"] is None


def test_import_status_of_a_missing_module() -> None:
    status = doctor._import_status("dexmove_no_such_module", ("dexmove-no-such-dist",))
    assert status["available"] is False
    assert status["version"] is None
    assert "ModuleNotFoundError" in status["error"]


def test_doctor_checks_a_hardware_config(tmp_path) -> None:
    from pathlib import Path

    import hardware.drivers

    example = Path(hardware.drivers.__file__).parent / "data" / "example_rig.yaml"
    result = runner.invoke(app, ["doctor", "--json", "--hardware", str(example)])
    report = json.loads(result.stdout)
    assert report["hardware"]["config"] == str(example)
    roles = {d["role"] for d in report["hardware"]["devices"]}
    assert {"arm", "hand", "tracker"} <= roles
    # no robot is connected here: some device check fails, and doctor says so with exit 1
    assert not report["hardware"]["ok"] and result.exit_code == 1
    bad = tmp_path / "rig.yaml"
    bad.write_text("arm: [1, 2\n")
    result = runner.invoke(app, ["doctor", "--hardware", str(bad)])
    assert result.exit_code == 2 and "rig.yaml" in result.output

"""The e-stop latch touches only its own file, is written atomically, and `dexmove hw stop` never crashes:
when the latch cannot be written the machine-wide one is set, with exit 2 and a clear error."""

from __future__ import annotations

import json
import os
import time

import numpy as np
import pytest
from typer.testing import CliRunner

from dexmove_app.cli.main import app
from hardware import estop
from hardware.errors import ConfigError
from hardware.estop import (
    LATCH_KEY,
    EstopFileError,
    clear_estop,
    emergency_stop,
    inspect_latch,
    read_estop,
    trigger_estop,
)
from hardware.safety import SafetyConfig, make_safe_rig
from hardware.scene import load_scene_text
from hardware.sim import build_sim

runner = CliRunner()
PASSWD = "root:x:0:0:root:/root:/bin/bash\n"
SCENE = """
name: estop
table: {size: [1.0, 0.8], friction: 0.5}
objects:
  - {name: book, shape: box, size: [0.21, 0.15, 0.03], mass: 0.5, pose: [0.1, -0.15, 0]}
"""


def _no_temp_files(folder):
    return [p.name for p in folder.iterdir() if p.name.endswith(".tmp")]


def test_the_latch_has_a_recognisable_format(tmp_path):
    latch = tmp_path / "estop.json"
    assert trigger_estop(latch, "person in the workspace") == latch
    body = json.loads(latch.read_text())
    assert body[LATCH_KEY] == 1 and body["reason"] == "person in the workspace" and body["pid"] == os.getpid()
    assert isinstance(body["time"], float) and "host" in body
    assert inspect_latch(latch)[0] == "latch" and read_estop(latch)["reason"] == "person in the workspace"
    trigger_estop(latch, "again")  # a latch may be replaced by a latch
    assert read_estop(latch)["reason"] == "again"
    assert clear_estop(latch) and not latch.exists() and not clear_estop(latch)
    assert _no_temp_files(tmp_path) == []


def test_a_latch_from_before_the_marker_is_still_one(tmp_path):
    old = tmp_path / "old.json"
    old.write_text(json.dumps({"reason": "old stop", "time": 1.0, "pid": 7}))
    assert read_estop(old)["reason"] == "old stop" and clear_estop(old)


@pytest.mark.parametrize("content", [PASSWD, "", "{}", '{"reason": "x"}', '{"dexmove_estop": 2, "reason": "x"}',
                                     "[1, 2]", "x" * 10_000])
def test_other_files_are_never_overwritten_or_removed(tmp_path, content):
    other = tmp_path / "passwd"
    other.write_text(content)
    with pytest.raises(EstopFileError, match="refusing to overwrite"):
        trigger_estop(other, "stop")
    with pytest.raises(EstopFileError, match="not removed"):
        clear_estop(other)
    assert other.read_text() == content
    assert read_estop(other)["reason"].endswith("treated as an emergency stop")  # fail-safe for the monitor
    assert _no_temp_files(tmp_path) == []


def test_directories_links_and_fifos_are_not_latches(tmp_path):
    (tmp_path / "target.json").write_text(PASSWD)
    os.symlink(tmp_path / "target.json", tmp_path / "link.json")
    os.mkfifo(tmp_path / "fifo.json")
    for name, what in (("link.json", "symbolic link"), ("fifo.json", "not a regular file")):
        with pytest.raises(EstopFileError, match=what):
            trigger_estop(tmp_path / name)
        with pytest.raises(EstopFileError, match=what):
            clear_estop(tmp_path / name)
    with pytest.raises(EstopFileError, match="is a directory"):
        trigger_estop(tmp_path)
    t0 = time.perf_counter()
    assert read_estop(tmp_path / "fifo.json") is not None  # set, and without blocking on the pipe
    assert time.perf_counter() - t0 < 1.0
    assert (tmp_path / "target.json").read_text() == PASSWD


def test_no_temporary_file_is_left_on_any_failure(tmp_path, monkeypatch):
    latch = tmp_path / "estop.json"

    def fail(*args, **kwargs):
        raise OSError(28, "No space left on device")

    for target in ("replace", "fsync"):
        with monkeypatch.context() as m:
            m.setattr(os, target, fail)
            with pytest.raises(EstopFileError, match="No space left"):
                trigger_estop(latch)
        assert _no_temp_files(tmp_path) == [] and not latch.exists()
    (tmp_path / "file").write_text("x")
    with pytest.raises(EstopFileError, match="folder cannot hold the latch"):
        trigger_estop(tmp_path / "file" / "estop.json")


def test_emergency_stop_falls_back_to_the_machine_latch(tmp_path):
    machine = tmp_path / "machine.json"
    outcome = emergency_stop(tmp_path, "stop", fallback=machine)
    assert outcome.set_at == machine and not outcome.ok and "is a directory" in outcome.errors[0]
    assert read_estop(machine)["reason"] == "stop"
    both_bad = emergency_stop(tmp_path, "stop", fallback=tmp_path)
    assert both_bad.set_at is None and len(both_bad.errors) == 1
    nul = emergency_stop(tmp_path / "a\x00b.json", "stop", fallback=machine)  # a path the system refuses
    assert nul.set_at == machine and "not a valid path" in nul.errors[0]
    assert read_estop(tmp_path / "a\x00b.json")["reason"].endswith("treated as an emergency stop")


def test_a_foreign_file_at_the_latch_path_stops_the_rig(tmp_path):
    other = tmp_path / "passwd"
    other.write_text(PASSWD)
    world, rig = build_sim(load_scene_text(SCENE, "estop.yaml"), cameras=False)
    safe = make_safe_rig(rig, SafetyConfig(estop_file=other))
    safe.connect()
    assert not safe.monitor.poll() and safe.arm.stopped
    assert "treated as an emergency stop" in safe.monitor.log("estop")[0].message
    safe.close()
    assert other.read_text() == PASSWD


def test_the_machine_latch_is_watched_too(tmp_path):
    world, rig = build_sim(load_scene_text(SCENE, "estop.yaml"), cameras=False)
    safe = make_safe_rig(rig, SafetyConfig(estop_file=tmp_path / "own.json", machine_estop_file=tmp_path / "m.json"))
    safe.connect()
    assert safe.monitor.poll()
    trigger_estop(tmp_path / "m.json", "set by hw stop's fallback")
    assert not safe.monitor.poll() and safe.arm.stopped and safe.hand.stopped
    safe.close()


# ---------------------------------------------------------------------- the CLI
def _cli(args):
    res = runner.invoke(app, args)
    assert res.exception is None or isinstance(res.exception, SystemExit), res.exception  # no traceback
    return res.exit_code, " ".join(res.output.split())


def test_hw_stop_on_a_directory_still_stops_and_exits_2(tmp_path):
    code, out = _cli(["hw", "stop", "--estop-file", str(tmp_path), "--reason", "hand too hot"])
    assert code == 2
    assert "is a directory" in out and f"emergency stop set: {estop.MACHINE_ESTOP_FILE}" in out
    assert read_estop(estop.MACHINE_ESTOP_FILE)["reason"] == "hand too hot"
    assert _no_temp_files(tmp_path) == []


def test_hw_stop_on_an_unwritable_path_still_stops_and_exits_2(tmp_path):
    (tmp_path / "file").write_text("x")
    code, out = _cli(["hw", "stop", "--estop-file", str(tmp_path / "file" / "estop.json")])
    assert code == 2 and "folder cannot hold the latch" in out
    assert read_estop(estop.MACHINE_ESTOP_FILE) is not None


def test_hw_stop_and_clear_leave_other_files_alone(tmp_path):
    other = tmp_path / "passwd"
    other.write_text(PASSWD)
    code, out = _cli(["hw", "stop", "--estop-file", str(other)])
    assert code == 2 and "refusing to overwrite" in out and other.read_text() == PASSWD
    code, out = _cli(["hw", "clear", "--estop-file", str(other)])
    assert code == 2 and "not removed" in out and other.read_text() == PASSWD


def test_hw_stop_with_an_unreadable_config_sets_the_machine_latch(tmp_path):
    bad = tmp_path / "rig.yaml"
    bad.write_text("name: [\n")
    code, out = _cli(["hw", "stop", "--config", str(bad)])
    assert code == 2 and "YAML syntax error" in out and read_estop(estop.MACHINE_ESTOP_FILE) is not None


def test_hw_stop_when_nothing_can_be_written_says_so(tmp_path, monkeypatch):
    monkeypatch.setattr(estop, "MACHINE_ESTOP_FILE", tmp_path)  # the fallback is a directory too
    code, out = _cli(["hw", "stop", "--estop-file", str(tmp_path)])
    assert code == 2 and "NO LATCH COULD BE SET" in out


def test_hw_stop_never_crashes(tmp_path, monkeypatch):
    def broken(*args, **kwargs):
        raise RuntimeError("a bug")

    monkeypatch.setattr(estop, "trigger_estop", broken)
    code, out = _cli(["hw", "stop", "--estop-file", str(tmp_path / "x.json")])
    assert code == 2 and "RuntimeError: a bug" in out and "NO LATCH COULD BE SET" in out


def test_safety_config_refuses_a_limit_that_is_switched_off():
    from hardware.interfaces.arm import WorkspaceBounds

    for lo, hi in [((-np.inf, -0.5, 0.0), (0.6, 0.5, 0.6)), ((-0.6, -0.5, 0.0), (0.6, 0.5, np.nan)),
                   ((0.6, -0.5, 0.0), (0.6, 0.5, 0.6))]:
        with pytest.raises(ConfigError, match="WorkspaceBounds"):
            WorkspaceBounds(lo, hi)
    for field, value in [("max_wrist_speed_m_s", np.inf), ("stale_after_s", np.nan), ("poll_period_s", -1.0)]:
        with pytest.raises(ConfigError, match=field):
            SafetyConfig(**{field: value})
    with pytest.raises(ConfigError, match="joint limits"):
        SafetyConfig(joint_upper_rad=(np.inf,) * 16)

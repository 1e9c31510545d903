"""The ``dexmove`` root app and the shared CLI helpers (exit-code map, JSON output)."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from dexmove_app import __version__
from dexmove_app.cli import _common
from dexmove_app.cli._common import ExitCode, cli_errors, print_json, run_app, run_cli, to_jsonable
from dexmove_app.cli.main import app, main
from hardware.errors import ConfigError, DeviceError, RegistryError, SafetyError, SceneError

runner = CliRunner()


# --- the root app ---------------------------------------------------------------------------


def test_help_lists_commands_and_exit_codes() -> None:
    result = runner.invoke(app, ["--help"])
    assert result.exit_code == 0
    for command in ("sim", "bench", "doctor"):
        assert command in result.stdout
    text = " ".join(result.stdout.split())
    assert "Exit codes: 0 done; 1 ran and failed; 2 bad input" in text


def test_version() -> None:
    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0
    assert result.stdout.strip() == f"dexmove {__version__}"


def test_main_returns_exit_code(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"dexmove {__version__}"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["no-such-command"], "No such command"),
        (["doctor", "--no-such-option"], "No such option"),
        (["sim", "--no-such-option"], "No such option"),
    ],
)
def test_main_usage_errors_exit_2_without_traceback(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(argv) == ExitCode.BAD_INPUT
    captured = capsys.readouterr()
    assert message in captured.err
    assert "Traceback" not in captured.err + captured.out


def test_sub_apps_are_registered() -> None:
    for name in ("sim", "bench"):
        result = runner.invoke(app, [name, "--help"])
        assert result.exit_code == 0, result.output
        assert f"dexmove {name}" in result.stdout


# --- the exit-code map, on a throwaway app ------------------------------------------------------


def _throwaway_app() -> typer.Typer:
    demo = typer.Typer()

    @demo.command()
    def fail(kind: str) -> None:
        errors: dict[str, BaseException] = {
            "config": ConfigError("option speed_m_s=-1 must be > 0"),
            "scene": SceneError("demo.yaml", ["objects[0].size_m: expected 3 numbers (line 4)"]),
            "device": DeviceError("hand 'allegro' did not answer on can0"),
            "safety": SafetyError("wrist target z=-0.100 m is outside the workspace"),
            "interrupt": KeyboardInterrupt(),
            "bug": ZeroDivisionError("division by zero"),
        }
        if kind == "exit3":
            raise typer.Exit(3)
        if kind != "ok":
            raise errors[kind]

    @demo.command()
    def wrapped(kind: str) -> None:
        with cli_errors():
            fail(kind)

    return demo


@pytest.mark.parametrize(
    ("kind", "code", "message"),
    [
        ("ok", ExitCode.OK, None),
        ("config", ExitCode.BAD_INPUT, "error: option speed_m_s=-1 must be > 0"),
        ("scene", ExitCode.BAD_INPUT, "objects[0].size_m: expected 3 numbers (line 4)"),
        ("device", ExitCode.FAILED, "error: hand 'allegro' did not answer on can0"),
        ("safety", ExitCode.FAILED, "outside the workspace"),
        ("interrupt", ExitCode.INTERRUPTED, None),  # Typer itself turns Ctrl-C into exit 130
        ("exit3", 3, None),
    ],
)
def test_run_app_maps_errors(
    kind: str, code: int, message: str | None, capsys: pytest.CaptureFixture[str]
) -> None:
    assert run_app(_throwaway_app(), ["fail", kind]) == code
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err + captured.out
    if message is not None:
        assert message in captured.err
        assert message not in captured.out  # errors go to stderr, stdout stays parseable


def test_run_app_lets_bugs_raise() -> None:
    with pytest.raises(ZeroDivisionError):
        run_app(_throwaway_app(), ["fail", "bug"])


@pytest.mark.parametrize(
    ("kind", "code"),
    [("ok", 0), ("config", 2), ("scene", 2), ("device", 1), ("safety", 1), ("interrupt", 130)],
)
def test_cli_errors_under_cli_runner(kind: str, code: int) -> None:
    result = runner.invoke(_throwaway_app(), ["wrapped", kind])
    assert result.exit_code == code, result.output
    assert "Traceback" not in result.output
    if code in (1, 2):
        assert result.stderr.startswith("error: ")


def test_run_cli_decorator_keeps_signature_and_maps_errors() -> None:
    demo = typer.Typer()

    @demo.command()
    @run_cli
    def load(path: Path, strict: bool = typer.Option(False, "--strict")) -> None:
        """Load a scene."""
        if strict:
            raise SceneError(str(path), ["table.size_m: must be positive"])
        typer.echo(f"loaded {path.name}")

    ok = runner.invoke(demo, ["scene.yaml"])
    assert ok.exit_code == 0
    assert ok.stdout.strip() == "loaded scene.yaml"
    bad = runner.invoke(demo, ["scene.yaml", "--strict"])
    assert bad.exit_code == 2
    assert "invalid scene file scene.yaml: 1 problem(s)" in bad.stderr
    assert "table.size_m: must be positive" in bad.stderr
    assert bad.stdout == ""
    assert "--strict" in runner.invoke(demo, ["--help"]).stdout


def test_exit_code_for() -> None:
    assert _common.exit_code_for(SceneError("x.yaml", [])) == ExitCode.BAD_INPUT
    assert _common.exit_code_for(DeviceError("x")) == ExitCode.FAILED
    assert _common.exit_code_for(RegistryError("unknown method 'x'; known methods: [...]")) == ExitCode.BAD_INPUT
    assert _common.exit_code_for(KeyboardInterrupt()) == ExitCode.INTERRUPTED
    assert _common.exit_code_for(ValueError("a bug")) is None


# --- JSON output --------------------------------------------------------------------------------


@dataclass
class _Result:
    name: str
    position_m: np.ndarray
    contact: float
    path: Path


def test_print_json_writes_strict_json(capsys: pytest.CaptureFixture[str]) -> None:
    result = _Result("box", np.array([0.1, -0.2, 0.0]), math.nan, Path("/tmp/out.png"))
    print_json({"result": result, "steps": np.int64(30), "ok": True, "tags": ("a", "b")})
    out = capsys.readouterr().out
    data = json.loads(out)  # parses
    assert data == {
        "result": {"name": "box", "position_m": [0.1, -0.2, 0.0], "contact": None, "path": "/tmp/out.png"},
        "steps": 30,
        "ok": True,
        "tags": ["a", "b"],
    }
    assert "NaN" not in out


def test_to_jsonable_rejects_unknown_types() -> None:
    with pytest.raises(TypeError, match="object"):
        to_jsonable(object())


# --- help, output width, logging ---------------------------------------------------------------


def test_rich_help_shows_flags_as_flags(capsys: pytest.CaptureFixture[str]) -> None:
    from dexmove_app.cli._common import prepare_command

    cmd = prepare_command(app, plain=False)
    assert cmd.main(["eval", "--help"], prog_name="dexmove", standalone_mode=False) == 0
    out = capsys.readouterr().out
    assert "--json" in out and "--only-failures" in out and "<int>" in out  # options that take values keep their type
    assert "<bool>" not in out


def test_piped_help_is_plain_with_paragraphs_on_one_line_and_examples_kept(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["eval", "--help"]) == 0
    out = capsys.readouterr().out
    assert "<bool>" not in out and "╭" not in out  # plain text, flags without a type
    assert "every method faces the same ones. Success is the paper's rule on the true final pose" in out
    assert "\n    dexmove eval --trials 3 --friction B --json\n" in out  # an example stays on its own line


def test_piped_output_is_not_wrapped(capsys: pytest.CaptureFixture[str]) -> None:
    _common.console.print("word " * 60)
    _common.err_console.print("word " * 60)
    captured = capsys.readouterr()
    assert captured.out.count("\n") == 1 and captured.err.count("\n") == 1


def test_reflow_joins_prose_lines_and_keeps_indented_blocks() -> None:
    text = "First line\ngoes on.\n\nA paragraph that\nbreaks here.\n\nExamples:\n  a --b\n  c"
    assert _common.reflow(text, plain=False) == "First line goes on.\n\nA paragraph that breaks here.\n\nExamples:\n  a --b\n  c"
    assert _common.reflow(text, plain=True).endswith("\b\nExamples:\n  a --b\n  c")


def test_shell_completion_is_offered(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    assert "--install-completion" in out and "--show-completion" in out


def test_log_file_gets_the_command_line_versions_seed_and_config(tmp_path: Path,
                                                                  capsys: pytest.CaptureFixture[str]) -> None:
    log = tmp_path / "run.log"
    argv = ["--log-file", str(log), "sim", "dryrun", "--no-video", "--seed", "3", "--command",
            "move the book 10 cm forward"]
    assert main(argv) == 0
    text = log.read_text()
    assert f"command line: dexmove --log-file {log} sim dryrun --no-video --seed 3" in text
    assert "versions: python" in text and "mujoco" in text and "seed: 3" in text
    assert '"command": "move the book 10 cm forward"' in text
    assert "plan 1: place book" in text  # the task's progress, from its events
    assert "move_object_to_pose: succeeded" in text  # the skill's outcome
    err = capsys.readouterr().err
    assert "command line:" not in err  # info goes to the file; the screen shows warnings unless -v


def test_verbose_logs_info_on_stderr_and_a_bad_level_is_bad_input(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["-v", "eval", "--method", "single_contact_push", "--trials", "1", "--objects", "book",
                 "--timeout-s", "0.3", "--no-progress", "--json"]) == 0
    err = capsys.readouterr().err
    assert "command line:" in err and "trial book/0" in err
    assert main(["--log-level", "loud", "doctor"]) == ExitCode.BAD_INPUT


def test_eval_suite_json_is_a_flag(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["eval", "suite", "--help"]) == 0
    line = next(ln for ln in capsys.readouterr().out.splitlines() if ln.strip().startswith("--json"))
    assert "<path>" not in line and "Print the suite result" in line
    assert main(["eval", "suite", "table1", "--json", "--plan", "--trials", "3"]) == 0
    assert json.loads(capsys.readouterr().out)["trials"] > 0

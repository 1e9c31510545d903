"""``dexmove tui`` through Typer's CliRunner: help with examples, bad input exits 2 before the screen opens."""

from __future__ import annotations

from typer.testing import CliRunner

from dexmove_app.cli.main import app, main


def test_help_has_examples_and_keys():
    result = CliRunner().invoke(app, ["tui", "--help"])
    assert result.exit_code == 0
    for needle in ("Examples:", "dexmove tui --layout", "--no-confirm", "--hardware", "Esc"):
        assert needle in result.output


def test_bad_input_exits_2_with_a_message(tmp_path, capsys):
    assert main(["tui", "--scene", "no_such_scene"]) == 2
    assert "no_such_scene" in capsys.readouterr().err
    assert main(["tui", "--layout", str(tmp_path / "missing.yaml")]) == 2
    assert "missing.yaml: no such file" in capsys.readouterr().err
    assert main(["tui", "--speed", "-1"]) == 2
    assert "--speed" in capsys.readouterr().err
    assert main(["tui", "--hardware", str(tmp_path / "rig.yaml")]) == 2
    assert "no such file" in capsys.readouterr().err
    rig = tmp_path / "rig.yaml"
    rig.write_text("{}\n")
    assert main(["tui", "--hardware", str(rig)]) == 2
    assert "--hardware needs --scene" in capsys.readouterr().err
    bad = tmp_path / "bad.yaml"
    bad.write_text("scene: default\ntargets:\n  zebra: [0, 0, 0]\n")
    assert main(["tui", "--layout", str(bad)]) == 2
    assert "zebra" in capsys.readouterr().err


def _leaf_commands(cmd, path=()):
    subs = getattr(cmd, "commands", None)
    if subs is None or (getattr(cmd, "invoke_without_command", False) and cmd.callback):
        yield path, cmd
    for name, sub in (subs or {}).items():
        yield from _leaf_commands(sub, (*path, name))


def test_every_command_help_shows_examples():
    """CLI polish (issue 8): `dexmove COMMAND --help` ends with examples, for every command."""
    from typer.main import get_command

    missing = []
    for path, _ in _leaf_commands(get_command(app)):
        if not path:
            continue
        out = CliRunner().invoke(app, [*path, "--help"]).output
        if "Example" not in out:
            missing.append(" ".join(path))
    assert not missing, f"commands whose --help has no examples: {missing}"

"""The ``dexmove`` command: the root Typer app and the console-script entry point.

Sub-commands live in one module per verb (``sim``, ``bench``, ``doctor``); each parses its arguments
and calls one library function. :func:`main` runs the app with the exit-code map of
:mod:`dexmove_app.cli._common`.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Annotated

import typer

from .. import __version__
from . import bench, sim
from . import data as data_cli
from . import eval as eval_cli
from . import hw as hw_cli
from . import record as record_cli
from . import synth as synth_cli
from . import tactile as tactile_cli
from . import train as train_cli
from ._common import LogLevel, configure_logging, run_app
from .doctor import doctor
from .parse import parse as parse_cmd
from .replay import replay as replay_cmd
from .report import report as report_cmd
from .run import run as run_cmd
from .tidy import tidy as tidy_cmd
from .tui import tui as tui_cmd

__all__ = ["app", "main"]

HELP = (
    "DexMove: tactile, non-prehensile pushing of tabletop objects with an Allegro hand on a Franka arm, "
    "in MuJoCo simulation or on the real robot (Allegro over CAN, Franka FR3, RealSense, tactile cameras, ArUco).\n\n"
    "Exit codes: 0 done; 1 ran and failed; 2 bad input (invalid scene file, config or option); "
    "130 interrupted.\n\n"
    "Shell completion: `dexmove --install-completion` (bash, zsh, fish, PowerShell)."
)

app = typer.Typer(name="dexmove", help=HELP, no_args_is_help=True, add_completion=True)
app.add_typer(sim.app, name="sim")
app.add_typer(bench.app, name="bench")
app.add_typer(tactile_cli.app, name="tactile")
app.add_typer(record_cli.app, name="record")
app.add_typer(synth_cli.app, name="synth")
app.add_typer(data_cli.app, name="data")
app.add_typer(train_cli.app, name="train")
app.add_typer(hw_cli.app, name="hw")
app.add_typer(eval_cli.app, name="eval")
app.command("doctor")(doctor)
app.command("parse")(parse_cmd)
app.command("run")(run_cmd)
app.command("tidy")(tidy_cmd)
app.command("tui")(tui_cmd)
app.command("report")(report_cmd)
app.command("replay")(replay_cmd)


def _print_version(value: bool) -> None:
    if value:
        typer.echo(f"dexmove {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(
        False, "--version", help="Print the version and exit.", callback=_print_version, is_eager=True
    ),
    verbose: Annotated[int, typer.Option(
        "--verbose", "-v", count=True, show_default=False,
        help="Log more on stderr: -v progress and decisions (info), -vv everything (debug).")] = 0,
    log_level: Annotated[LogLevel | None, typer.Option("--log-level", help="Log level on stderr (overrides -v).")] = None,
    log_file: Annotated[Path | None, typer.Option("--log-file", help="Also log to this file (appended; at least info: "
                                                                     "the command line, versions, seed and config).")] = None,
) -> None:
    """Root options (the help text is ``HELP``): logging for every command."""
    configure_logging(verbose, log_level, log_file)


def main(argv: Sequence[str] | None = None) -> int:
    """Console-script entry point: run ``dexmove`` and return its exit code (``argv`` defaults to sys.argv)."""
    return run_app(app, argv, prog_name="dexmove")


if __name__ == "__main__":
    sys.exit(main())

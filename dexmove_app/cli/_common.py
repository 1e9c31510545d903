"""Helpers shared by every ``dexmove`` command: consoles, JSON output and the error-to-exit-code map.

Exit codes (the same for every command, documented in ``dexmove --help``):

====  ======================================================================
0     done
1     ran and failed (a :class:`~hardware.errors.DexMoveError`: device, safety, ...)
2     bad input (a :class:`~hardware.errors.ConfigError` such as an invalid scene file, an unknown name
      (:class:`~hardware.errors.RegistryError`), or a usage
      error: unknown option, missing argument)
130   interrupted (Ctrl-C)
====  ======================================================================

A command body that calls the library is wrapped in :func:`run_cli` (a decorator) or
:func:`cli_errors` (a context manager) so that expected errors print one message on stderr instead of
a traceback. :func:`run_app` applies the same mapping around a whole Typer app; ``dexmove``'s
``main()`` uses it. Unexpected exceptions (bugs) are not caught and keep their traceback.

**Output.** In a terminal, text wraps at the terminal's width; piped or redirected, it does not wrap at all
(one line stays one line). ``--help`` is Rich's in a terminal and plain text, unwrapped, when piped
(:func:`prepare_command`), and shows flags as flags either way.

**Logging.** Every module logs through ``logging.getLogger(__name__)``; :func:`configure_logging` (the root
options ``-v/--verbose``, ``--log-level``, ``--log-file``) sends the DexMove packages' records to stderr
(warnings by default) and to a file, and :func:`log_command_start` writes what a long command was asked to
do - the command line, versions, seed and configuration - at its start.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import importlib.metadata
import inspect
import json
import logging
import math
import platform
import shlex
import sys
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path, PurePath
from typing import Annotated, Any, Literal, ParamSpec, TypeVar

import typer
from rich.console import Console
from rich.logging import RichHandler
from rich.text import Text

from hardware.errors import ConfigError, DexMoveError, RegistryError
from hardware.rig import Perception

from ..events import EVENTS_LOGGER

try:  # Typer >= 0.2x vendors click: its usage errors derive from typer.TyperException
    from typer import TyperException as _UsageError
except ImportError:  # older Typer on top of click
    from click import ClickException as _UsageError  # type: ignore[assignment]

__all__ = [
    "RAY_HELP",
    "ExitCode",
    "working",
    "LogLevel",
    "cli_errors",
    "configure_logging",
    "console",
    "err_console",
    "exit_code_for",
    "log_command_start",
    "prepare_command",
    "print_json",
    "report_error",
    "run_app",
    "run_cli",
    "to_jsonable",
]

PIPED_WIDTH = 1000
"""Width (columns) output is laid out at when it goes to a pipe or a file: wide enough that nothing wraps
(tables take only the width their cells need)."""


def _console(stderr: bool) -> Console:
    stream = sys.stderr if stderr else sys.stdout
    tty = stream.isatty()
    return Console(stderr=stderr, soft_wrap=not tty, width=None if tty else PIPED_WIDTH)


console = _console(stderr=False)
"""Human-readable output (stdout): wrapped at the terminal's width, or not at all when piped."""
err_console = _console(stderr=True)
"""Errors, warnings, logging and progress (stderr), so that stdout stays parseable."""
logger = logging.getLogger(__name__)


@contextmanager
def working(what: str) -> Iterator[None]:
    """Progress for a command that works a while without a bar of its own: a spinner on stderr in a terminal,
    else one line saying what it is doing (so a log or a pipe shows it started)."""
    if err_console.is_terminal:
        with err_console.status(what):
            yield
    else:
        err_console.print(f"{what} ...", markup=False, highlight=False)
        yield

PerceptionOpt = Annotated[Perception, typer.Option(
    "--perception", help="Simulation: where the skill's object clouds come from - camera (the three simulated "
                         "depth cameras, masks and fusion, as on the robot) or model (privileged: the exact "
                         "scene model at the tracked pose, faster; reported as such).")]

RAY_HELP = ("Run the trials as Ray tasks: 'auto' (the running cluster), 'host:port', or 'local' (a one-node "
            "cluster of --workers CPUs started here). Results equal the local workers'.")
"""The help of every ``--ray`` option that runs trials (``eval``, ``eval suite``, ``record rollouts``)."""


class ExitCode(enum.IntEnum):
    """Process exit status of every ``dexmove`` command."""

    OK = 0
    FAILED = 1
    BAD_INPUT = 2
    INTERRUPTED = 130


def exit_code_for(exc: BaseException) -> ExitCode | None:
    """The exit code an expected error maps to, or None for an unexpected one (a bug)."""
    if isinstance(exc, KeyboardInterrupt):
        return ExitCode.INTERRUPTED
    if isinstance(exc, ConfigError | RegistryError | _UsageError):  # an unknown name is bad input too
        return ExitCode.BAD_INPUT
    if isinstance(exc, DexMoveError):
        return ExitCode.FAILED
    return None


def report_error(exc: BaseException) -> None:
    """Print ``error: <message>`` on stderr (no traceback)."""
    if isinstance(exc, KeyboardInterrupt):
        err_console.print(Text("interrupted", style="yellow"))
        return
    message = str(exc) or type(exc).__name__
    err_console.print(Text.assemble(("error: ", "bold red"), message), soft_wrap=True)


@contextmanager
def cli_errors() -> Iterator[None]:
    """Turn expected errors raised inside the block into a message and ``typer.Exit(code)``."""
    try:
        yield
    except (DexMoveError, KeyboardInterrupt) as exc:
        code = exit_code_for(exc)
        assert code is not None
        report_error(exc)
        raise typer.Exit(int(code)) from None


P = ParamSpec("P")
R = TypeVar("R")


def run_cli(fn: Callable[P, R]) -> Callable[P, R]:
    """Decorator for a command function: apply :func:`cli_errors` around its body.

    Put it *below* ``@app.command()`` so Typer registers the wrapped function; the signature (and so
    the options) is preserved through ``functools.wraps``.
    """

    @functools.wraps(fn)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        with cli_errors():
            return fn(*args, **kwargs)

    return wrapper


def run_app(app: typer.Typer, argv: Sequence[str] | None = None, prog_name: str = "dexmove") -> int:
    """Run a Typer app with the exit-code map applied; returns the exit code instead of exiting.

    ``argv`` defaults to ``sys.argv[1:]``.
    """
    global _INVOCATION
    _INVOCATION = list(sys.argv[1:] if argv is None else argv)
    try:
        command = prepare_command(app)
        result = command.main(args=None if argv is None else list(argv), prog_name=prog_name, standalone_mode=False)
    except _UsageError as exc:  # bad option, missing argument, bad value; help for a bare group
        show = getattr(exc, "show", None)
        if callable(show):
            show(file=sys.stderr)
        else:
            report_error(exc)
        return int(ExitCode.BAD_INPUT)
    except typer.Abort:  # end of input at a prompt, or a command gave up on purpose
        err_console.print(Text("aborted", style="yellow"))
        return int(ExitCode.FAILED)
    except (DexMoveError, KeyboardInterrupt) as exc:
        code = exit_code_for(exc)
        assert code is not None
        report_error(exc)
        return int(code)
    # Without standalone mode click returns typer.Exit's code, or whatever the command returned.
    return result if isinstance(result, int) and not isinstance(result, bool) else int(ExitCode.OK)


def to_jsonable(obj: Any) -> Any:
    """Convert results (dataclasses, numpy values, paths, enums, tuples, sets) to JSON-ready values.

    Non-finite floats (NaN, inf) become ``null`` so that the output is strict JSON.
    """
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if obj is None or isinstance(obj, bool | int | str):
        return obj
    if isinstance(obj, enum.Enum):
        return to_jsonable(obj.value)
    if isinstance(obj, PurePath):
        return str(obj)
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple | set | frozenset):
        items = sorted(obj, key=repr) if isinstance(obj, set | frozenset) else obj
        return [to_jsonable(v) for v in items]
    if hasattr(obj, "model_dump"):  # pydantic models
        return to_jsonable(obj.model_dump(mode="json"))
    if hasattr(obj, "tolist"):  # numpy arrays and scalars, torch tensors
        return to_jsonable(obj.tolist())
    raise TypeError(f"cannot write {type(obj).__name__} as JSON: {obj!r}")


def print_json(obj: Any) -> None:
    """Write ``obj`` to stdout as indented, strict JSON (plain text, no colour), one document per call."""
    typer.echo(json.dumps(to_jsonable(obj), indent=2, allow_nan=False))


# --- help -------------------------------------------------------------------------------------------


def reflow(text: str | None, plain: bool) -> str | None:
    """A docstring as help: the lines of each prose paragraph joined into one (the help formatter wraps them
    at the terminal's width, not where the source broke them); a paragraph with indented lines (examples)
    keeps its lines, marked for click's plain formatter with ``\\b`` when ``plain``."""
    if not text:
        return text
    out = []
    for para in inspect.cleandoc(text).split("\n\n"):
        lines = para.splitlines()
        if any(line[:1].isspace() for line in lines[1:]):
            out.append(("\b\n" if plain else "") + para)
        else:
            out.append(" ".join(line.strip() for line in lines))
    return "\n\n".join(out)


def _walk(cmd: Any) -> Iterator[Any]:
    yield cmd
    for sub in getattr(cmd, "commands", {}).values():
        yield from _walk(sub)


def prepare_command(app: typer.Typer, plain: bool | None = None) -> Any:
    """The click command of ``app``, its help ready for where it goes: Rich (wrapped at the terminal's width)
    in a terminal, plain text not wrapped at all when ``plain`` (default: stdout is not a terminal); every
    help paragraph reflowed (:func:`reflow`) and every flag shown as a flag (Typer prints ``<bool>`` after
    flags in Rich help: an empty metavar stops it)."""
    plain = (not sys.stdout.isatty()) if plain is None else plain
    app.rich_markup_mode = None if plain else "rich"
    root = typer.main.get_command(app)
    if plain:
        root.context_settings = {**root.context_settings, "max_content_width": PIPED_WIDTH,
                                 "terminal_width": PIPED_WIDTH}
    for cmd in _walk(root):
        cmd.help = reflow(cmd.help, plain)
        help_option = cmd.get_help_option(typer.Context(cmd))
        for param in [*cmd.params, *([help_option] if help_option is not None else [])]:
            if getattr(param, "is_flag", False) and not getattr(param, "count", False):
                param.metavar = ""
    return root


# --- logging ----------------------------------------------------------------------------------------

LogLevel = Literal["debug", "info", "warning", "error"]
"""The levels ``--log-level`` takes."""
LOG_PACKAGES = ("hardware", "dexmove", "skills", "tasks", "dexmove_app")
"""The packages whose loggers :func:`configure_logging` sets up (third-party libraries keep their own)."""
LOG_FORMAT = "%(asctime)s %(levelname)-7s %(name)s: %(message)s"


def configure_logging(verbose: int = 0, level: LogLevel | None = None, file: Path | None = None) -> None:
    """Log the DexMove packages to stderr at ``level`` (default: warnings; ``-v`` info, ``-vv`` debug) and,
    with ``file``, to that file (appended) at that level or info, whichever says more. Calling it again
    replaces what an earlier call set up."""
    name = level or ("debug" if verbose >= 2 else "info" if verbose == 1 else "warning")
    screen_level = getattr(logging, name.upper())
    file_level = min(screen_level, logging.INFO) if file is not None else screen_level
    if err_console.is_terminal:
        screen: logging.Handler = RichHandler(console=err_console, show_path=False, show_time=False,
                                              level=screen_level, markup=False, rich_tracebacks=False)
    else:  # piped: plain lines (Rich would pad each record to the unwrapped console width)
        screen = logging.StreamHandler(sys.stderr)
        screen.setLevel(screen_level)
        screen.setFormatter(logging.Formatter("%(levelname)-8s %(message)s"))
    screen.addFilter(lambda record: record.name != EVENTS_LOGGER)  # printed as they happen already
    handlers: list[logging.Handler] = [screen]
    if file is not None:
        file.parent.mkdir(parents=True, exist_ok=True)
        fh = logging.FileHandler(file, encoding="utf-8")
        fh.setLevel(file_level)
        fh.setFormatter(logging.Formatter(LOG_FORMAT))
        handlers.append(fh)
    for pkg in LOG_PACKAGES:
        lg = logging.getLogger(pkg)
        for h in [h for h in lg.handlers if getattr(h, "_dexmove", False)]:
            lg.removeHandler(h)
            h.close()
        for h in handlers:
            h._dexmove = True  # type: ignore[attr-defined]
            lg.addHandler(h)
        lg.setLevel(min(screen_level, file_level))


VERSIONED = ("dexmove", "numpy", "mujoco", "torch", "typer", "rerun-sdk")
"""Distributions whose versions a long command logs at its start."""


def versions() -> dict[str, str]:
    """Python and the installed versions of :data:`VERSIONED` (without importing them)."""
    out = {"python": platform.python_version()}
    for dist in VERSIONED:
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out


_INVOCATION: list[str] | None = None
"""The arguments of the running ``dexmove`` command (set by :func:`run_app`)."""


def command_line() -> str:
    """The command as typed: ``dexmove`` and its arguments (under :func:`run_app`), else ``sys.argv``."""
    if _INVOCATION is not None:
        return shlex.join(["dexmove", *_INVOCATION])
    return shlex.join(sys.argv)


def log_command_start(seed: int | None = None, config: Any = None) -> None:
    """Log (info) the command line, the versions, the seed and the configuration of a long command."""
    logger.info("command line: %s", command_line())
    logger.info("versions: %s", ", ".join(f"{k} {v}" for k, v in versions().items()))
    if seed is not None:
        logger.info("seed: %s", seed)
    if config is not None:
        logger.info("config: %s", json.dumps(to_jsonable(config), sort_keys=True, allow_nan=False, default=str))

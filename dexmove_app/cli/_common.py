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
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import json
import math
import sys
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import PurePath
from typing import Any, ParamSpec, TypeVar

import typer
from rich.console import Console
from rich.text import Text

from hardware.errors import ConfigError, DexMoveError, RegistryError

try:  # Typer >= 0.2x vendors click: its usage errors derive from typer.TyperException
    from typer import TyperException as _UsageError
except ImportError:  # older Typer on top of click
    from click import ClickException as _UsageError  # type: ignore[assignment]

__all__ = [
    "RAY_HELP",
    "ExitCode",
    "cli_errors",
    "console",
    "err_console",
    "exit_code_for",
    "print_json",
    "report_error",
    "run_app",
    "run_cli",
    "to_jsonable",
]

console = Console()
"""Human-readable output (stdout)."""
err_console = Console(stderr=True)
"""Errors, warnings and progress (stderr), so that stdout stays parseable."""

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
    try:
        result = app(args=None if argv is None else list(argv), prog_name=prog_name, standalone_mode=False)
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

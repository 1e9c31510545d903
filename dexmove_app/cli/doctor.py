"""``dexmove doctor``: report versions, rendering backends, display and optional hardware libraries."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer
from rich.console import Group
from rich.table import Table
from rich.text import Text

from ..doctor import collect_report
from ._common import ExitCode, console, print_json, run_cli

__all__ = ["doctor", "render_report"]

_YES = Text("yes", style="green")
_NO = Text("no", style="red")
_MISSING = Text("missing", style="yellow")


def _cells(*values: str | Text) -> list[Text]:
    """Table cells as Text, so that brackets (``dexmove[hardware]``) are not read as rich markup."""
    return [v if isinstance(v, Text) else Text(v) for v in values]


def _packages_table(report: dict[str, Any]) -> Table:
    table = Table(title="Python and required packages", title_justify="left")
    table.add_column("package")
    table.add_column("version")
    table.add_column("imports")
    table.add_column("note", overflow="fold")
    python = report["python"]
    table.add_row(*_cells("python", python["version"], _YES, python["executable"]))
    for name, status in report["packages"].items():
        table.add_row(
            *_cells(
                name, status["version"] or "-", _YES if status["available"] else _NO, status["error"] or ""
            )
        )
    torch = report["torch"]
    cuda = (
        f"CUDA {torch['cuda_version']}: {', '.join(torch['devices'])}"
        if torch["cuda_available"]
        else "CPU only"
    )
    table.add_row(
        *_cells("torch CUDA", torch["cuda_version"] or "-", _YES if torch["cuda_available"] else _NO, cuda)
    )
    return table


def _rendering_table(report: dict[str, Any]) -> Table:
    rendering = report["rendering"]
    table = Table(title="MuJoCo rendering", title_justify="left")
    table.add_column("backend")
    table.add_column("works")
    table.add_column("note", overflow="fold")
    for backend, probe in rendering["backends"].items():
        note = (probe["renderer"] or "") if probe["ok"] else (probe["error"] or "")
        table.add_row(*_cells(f"MUJOCO_GL={backend}", _YES if probe["ok"] else _NO, note))
    selected = rendering["selected"]
    if selected is None:
        table.add_row(
            *_cells(
                "DexMove uses",
                _NO,
                "no offscreen backend works: install libegl1 or libosmesa6 (bash install.sh)",
            )
        )
    else:
        how = "from $MUJOCO_GL" if rendering["source"] == "MUJOCO_GL" else "first working backend"
        works = rendering["backends"].get(selected, {}).get("ok", False)
        table.add_row(*_cells("DexMove uses", Text(selected, style="green" if works else "red"), how))
    display = report["display"]
    where = (
        display["DISPLAY"]
        or display["WAYLAND_DISPLAY"]
        or "none: the interactive viewer cannot open a window"
    )
    table.add_row(*_cells("display", _YES if display["available"] else _NO, where))
    return table


def _optional_table(report: dict[str, Any]) -> Table:
    table = Table(title="Optional libraries", title_justify="left")
    table.add_column("library")
    table.add_column("for")
    table.add_column("status")
    table.add_column("install", overflow="fold")
    for name, status in report["optional"].items():
        state = Text(status["version"] or "yes", style="green") if status["available"] else _MISSING
        table.add_row(*_cells(name, status["purpose"], state, status["install"] or ""))
    return table


def _plugins_table(report: dict[str, Any]) -> Table | Text:
    rows = [(kind, name, status) for kind, plugins in report.get("plugins", {}).items()
            for name, status in plugins.items()]
    if not rows:
        return Text("No skill or goal-parser plugins installed (docs/plugins.md).", style="dim")
    table = Table(title="Plugins", title_justify="left")
    table.add_column("kind")
    table.add_column("name")
    table.add_column("status", overflow="fold")
    for kind, name, status in rows:
        state = Text("ok", style="green") if status["ok"] else Text(status["problem"] or "broken", style="red")
        table.add_row(*_cells(kind.rstrip("s"), name, state))
    return table


def render_report(report: dict[str, Any]) -> Group:
    """The doctor report as rich tables, with a one-line verdict."""
    if report["ok"]:
        verdict = Text("All required packages import.", style="bold green")
    else:
        verdict = Text(
            f"Missing or broken required packages: {', '.join(report['missing_required'])}. "
            "Run `bash install.sh` to install them.",
            style="bold red",
        )
    return Group(_packages_table(report), _rendering_table(report), _optional_table(report),
                 _plugins_table(report), verdict)


@run_cli
def doctor(
    json_output: bool = typer.Option(False, "--json", help="Print the report as JSON instead of tables."),
    hardware: Path | None = typer.Option(  # noqa: B008 - Typer's declaration style
        None, "--hardware", help="Also validate this hardware config and connect to each device (read-only)."
    ),
) -> None:
    """Check this machine: versions, CUDA, MuJoCo rendering, display, hardware libraries.

    Exits 1 when a required package is missing or, with --hardware, when a device fails its check; a
    missing optional library gets an install hint. A bad hardware config exits 2.

    Examples:
      dexmove doctor
      dexmove doctor --hardware rig.yaml --json
    """
    report = collect_report()
    devices_ok = True
    results = None
    if hardware is not None:
        from hardware.drivers.check import (
            check_hardware,  # lazy: only this command needs it (`dexmove --help` stays fast)
        )
        from hardware.drivers.config import (
            load_hardware_config,  # lazy: only this command needs it (`dexmove --help` stays fast)
        )

        results = check_hardware(load_hardware_config(hardware), connect=True)
        devices_ok = all(r.ok for r in results)
        report["hardware"] = {"config": str(hardware), "ok": devices_ok, "devices": results}
    if json_output:
        print_json(report)
    else:
        console.print(render_report(report))
        if results is not None:
            from .hw import checks_table  # lazy: only this command needs it (`dexmove --help` stays fast)

            console.print(checks_table(results, f"Hardware ({hardware})"))
    if not report["ok"] or not devices_ok:
        raise typer.Exit(int(ExitCode.FAILED))

"""``dexmove report RESULTS --out DIR``: plots and Markdown tables of evaluation results."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ._common import console, print_json, run_cli

__all__ = ["report"]


def report(
    results: Annotated[Path, typer.Argument(help="`dexmove eval --json` output, or a `dexmove eval --out` JSONL file.")],
    out: Annotated[Path, typer.Option("--out", help="Folder for the plots, report.md and tables.json.")],
    fmt: Annotated[str, typer.Option("--format", help="Plot file format: png, svg or pdf.")] = "png",
    json_out: Annotated[bool, typer.Option("--json", help="Print the files written and the tables as JSON.")] = False,
) -> None:
    """Render plots (matplotlib) and Markdown tables of an evaluation's per-trial results.

    Success per object with Wilson 95 % intervals, success by initial yaw error bin (0-30, 30-60,
    60-90 deg, the paper's Table 1 bins) and mean execution time by pushing distance (0-15, 15-30,
    30-45 cm, Table 2), per method when the file holds several. Exit 0 when the report is written, 2 for
    a missing or malformed results file.

    Examples:
      dexmove eval --trials 10 --json > results.json && dexmove report results.json --out report/
      dexmove eval --out results.jsonl && dexmove report results.jsonl --out report/ --format svg
    """
    _report(results, out, fmt, json_out)


@run_cli
def _report(results: Path, out: Path, fmt: str, json_out: bool) -> None:
    from ..reporting import (
        render_eval_report,  # lazy: only this command needs it (`dexmove --help` stays fast)
    )

    written = render_eval_report(results, out, fmt)
    if json_out:
        print_json(written)
        return
    for m, cell in written["tables"]["overall"].items():
        rate = "-" if cell["success_rate"] is None else f"{100 * cell['success_rate']:.1f}%"
        console.print(f"[bold]{m}[/]: success {rate} ({cell['successes']}/{cell['n']})")
    for f in written["files"]:
        console.print(f"wrote {f}")

"""Plots of the suite report, drawn with the shared primitives of :mod:`dexmove_app.reporting.plots`:
success by yaw bin and friction (grouped bars, Wilson 95 % intervals), mean time by distance (bars,
standard deviation of the successful trials' times), success against tactile noise (lines with
interval bands). The paper's figures are drawn as extra series (no intervals: the paper gives none).
"""

from __future__ import annotations

import statistics
from pathlib import Path
from typing import Any

from . import paper_numbers as P
from .suite_report import DIST_BINS, PAPER_DIST_BINS, YAW_BINS, _methods, _objects, _one
from .suite_tables import NOISE_SIGMAS

__all__ = ["write_plots"]

PAPER_N = 30


def _ours(cell: dict[str, Any] | None) -> dict[str, Any] | None:
    return None if cell is None or cell.get("unavailable") or not cell.get("n") else cell


def _paper(pct: float) -> dict[str, Any]:
    return {"success_rate": pct / 100, "success_ci95": [pct / 100, pct / 100], "n": PAPER_N}


def plot_table1(result: dict[str, Any], path: Path) -> bool:
    from ..reporting.plots import plot_success_bars  # lazy: matplotlib loads only when a plot is drawn

    groups = [(b, f) for b in YAW_BINS for f in ("A", "B")]
    table: dict[str, dict[str, Any]] = {}
    for m in _methods(result, "table1"):
        cells = {f"{b} deg {f}": _ours(_one(result, "table1", method=m, friction=f, bin=b)) for b, f in groups}
        if any(cells.values()):
            table[f"{m} (sim)"] = {g: c for g, c in cells.items() if c}
        for row in P.PAPER_ROWS.get(m, ()):
            if row in P.TABLE1:
                table[f"{row} (paper)"] = {f"{b} deg {f}": _paper(P.TABLE1[row][f, b]) for b, f in groups}
    if not any(k.endswith("(sim)") for k in table):
        return False
    plot_success_bars(table, path, title="Table 1: success by yaw change and friction (A / B)", xlabel="yaw change, friction")
    return True


def plot_table2(result: dict[str, Any], path: Path) -> bool:
    from ..reporting.plots import plot_value_bars  # lazy: matplotlib loads only when a plot is drawn

    table: dict[str, dict[str, tuple[float | None, float | None, int]]] = {}
    for m in _methods(result, "table2"):
        row: dict[str, tuple[float | None, float | None, int]] = {}
        for b in DIST_BINS:
            c = _ours(_one(result, "table2", method=m, bin=b))
            if c is None or c.get("mean_time_s") is None:
                continue
            times = [t["time_s"] for t in result["runs"][c["run_id"]]["trials"] if t["success"] and t.get("time_s")]
            row[f"{b} cm"] = (c["mean_time_s"], statistics.pstdev(times) if len(times) > 1 else None, c["successes"])
        if row:
            table[f"{m} (sim)"] = row
        for paper_row in P.PAPER_ROWS.get(m, ()):
            if paper_row in P.TABLE2:
                table[f"{paper_row} (paper)"] = {f"{b} cm": (P.TABLE2[paper_row][PAPER_DIST_BINS[b]], None, PAPER_N)
                                                 for b in DIST_BINS}
    if not any(k.endswith("(sim)") for k in table):
        return False
    plot_value_bars(table, path, ylabel="mean time of successes (s)", title="Table 2: execution time by distance",
                    xlabel="pushing distance")
    return True


def plot_table4(result: dict[str, Any], path: Path) -> bool:
    from ..reporting.plots import plot_series  # lazy: matplotlib loads only when a plot is drawn

    series: dict[str, list[float | None]] = {}
    bands: dict[str, tuple[list[float], list[float]]] = {}
    for o in _objects(result, "table4"):
        for m in _methods(result, "table4"):
            cells = [_ours(_one(result, "table4", method=m, object=o, sigma=s)) for s in NOISE_SIGMAS]
            if not any(cells):
                continue
            name = f"{m}, {o} (sim)"
            series[name] = [None if c is None else 100 * c["success_rate"] for c in cells]
            bands[name] = ([100 * c["success_ci95"][0] if c else float("nan") for c in cells],
                           [100 * c["success_ci95"][1] if c else float("nan") for c in cells])
        if o in P.TABLE4 and series:
            series[f"DexMove, {o} (paper)"] = [P.TABLE4[o][s][1] for s in NOISE_SIGMAS]
    if not bands:
        return False
    plot_series(list(NOISE_SIGMAS), series, path, xlabel="tactile noise sigma (normalised V)", ylabel="success (%)",
                title="Table 4: success against tactile noise", bands=bands)
    return True


def write_plots(result: dict[str, Any], out_dir: str | Path) -> dict[str, str]:
    """The plots whose table is in ``result`` and has at least one cell of ours; ``{name: path}``."""
    out = Path(out_dir)
    made: dict[str, str] = {}
    for table, name, fn in (("table1", "success_by_yaw.png", plot_table1), ("table2", "time_by_distance.png", plot_table2),
                            ("table4", "success_by_noise.png", plot_table4)):
        if table in result.get("tables", []) and fn(result, out / name):
            made[name.removesuffix(".png")] = str(out / name)
    return made

"""Plots of the suite report (matplotlib, Agg backend, PNG): success by yaw bin, time by distance, success
against tactile noise. Ours are solid lines with Wilson 95 % error bars, the paper's dotted.

(``dexmove_app/reporting/`` did not exist when the suite was written; these plots are self-contained.)
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from . import paper_numbers as P
from .suite_report import DIST_BINS, PAPER_DIST_BINS, YAW_BINS, _methods, _objects, _one
from .suite_tables import NOISE_SIGMAS

__all__ = ["write_plots"]


def _figure():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _err(cell: dict[str, Any] | None) -> tuple[float, float, float] | None:
    if not cell or cell.get("unavailable") or not cell.get("n"):
        return None
    p = 100 * cell["success_rate"]
    lo, hi = (100 * v for v in cell["success_ci95"])
    return p, p - lo, hi - p


def _series(ax, xs, cells, label, **kw) -> bool:
    pts = [(x, e) for x, c in zip(xs, cells, strict=True) if (e := _err(c)) is not None]
    if not pts:
        return False
    ax.errorbar([x for x, _ in pts], [e[0] for _, e in pts],
                yerr=[[e[1] for _, e in pts], [e[2] for _, e in pts]], capsize=3, marker="o", label=label, **kw)
    return True


def plot_table1(result: dict[str, Any], path: Path) -> bool:
    plt = _figure()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    drawn = False
    xs = list(range(len(YAW_BINS)))
    for ax, fric in zip(axes, ("A", "B"), strict=True):
        for m in _methods(result, "table1"):
            cells = [_one(result, "table1", method=m, friction=fric, bin=b) for b in YAW_BINS]
            drawn |= _series(ax, xs, cells, f"{m} (sim)")
            for row in P.PAPER_ROWS.get(m, ()):
                if row in P.TABLE1:
                    ax.plot(xs, [P.TABLE1[row][fric, b] for b in YAW_BINS], ":", marker="x", label=f"{row} (paper)")
        ax.set_xticks(xs, [f"{b} deg" for b in YAW_BINS])
        ax.set_title(f"Fric. {fric}")
        ax.set_ylim(-5, 105)
        ax.set_xlabel("yaw change")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("success (%)")
    axes[1].legend(fontsize=7, loc="lower left")
    fig.suptitle("Table 1: success by yaw change")
    fig.tight_layout()
    if drawn:
        fig.savefig(path, dpi=110)
    plt.close(fig)
    return drawn


def plot_table2(result: dict[str, Any], path: Path) -> bool:
    plt = _figure()
    fig, ax = plt.subplots(figsize=(6, 4))
    xs = list(range(len(DIST_BINS)))
    drawn = False
    for m in _methods(result, "table2"):
        cells = [_one(result, "table2", method=m, bin=b) for b in DIST_BINS]
        pts = [(x, c["mean_time_s"]) for x, c in zip(xs, cells, strict=True)
               if c and not c.get("unavailable") and c.get("mean_time_s") is not None]
        if pts:
            ax.plot([p[0] for p in pts], [p[1] for p in pts], marker="o", label=f"{m} (sim)")
            drawn = True
        for row in P.PAPER_ROWS.get(m, ()):
            if row in P.TABLE2:
                ax.plot(xs, [P.TABLE2[row][PAPER_DIST_BINS[b]] for b in DIST_BINS], ":", marker="x", label=f"{row} (paper)")
    ax.set_xticks(xs, [f"{b} cm" for b in DIST_BINS])
    ax.set_xlabel("pushing distance")
    ax.set_ylabel("mean time of successes (s)")
    ax.set_title("Table 2: execution time by distance")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    if drawn:
        fig.savefig(path, dpi=110)
    plt.close(fig)
    return drawn


def plot_table4(result: dict[str, Any], path: Path) -> bool:
    plt = _figure()
    fig, ax = plt.subplots(figsize=(6, 4))
    drawn = False
    for o in _objects(result, "table4"):
        for m in _methods(result, "table4"):
            cells = [_one(result, "table4", method=m, object=o, sigma=s) for s in NOISE_SIGMAS]
            drawn |= _series(ax, list(NOISE_SIGMAS), cells, f"{m}, {o} (sim)")
        if o in P.TABLE4:
            ax.plot(NOISE_SIGMAS, [P.TABLE4[o][s][1] for s in NOISE_SIGMAS], ":", marker="x", label=f"DexMove, {o} (paper)")
    ax.set_xlabel("tactile noise sigma (normalised V)")
    ax.set_ylabel("success (%)")
    ax.set_ylim(-5, 105)
    ax.set_title("Table 4: success against tactile noise")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    if drawn:
        fig.savefig(path, dpi=110)
    plt.close(fig)
    return drawn


def write_plots(result: dict[str, Any], out_dir: str | Path) -> dict[str, str]:
    """The plots whose table is in ``result`` and has at least one cell of ours; ``{name: path}``."""
    out = Path(out_dir)
    made: dict[str, str] = {}
    for table, name, fn in (("table1", "success_by_yaw.png", plot_table1), ("table2", "time_by_distance.png", plot_table2),
                            ("table4", "success_by_noise.png", plot_table4)):
        if table in result.get("tables", []) and fn(result, out / name):
            made[name.removesuffix(".png")] = str(out / name)
    return made

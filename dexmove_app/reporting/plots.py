"""Plotting primitives for evaluation reports (matplotlib, Agg backend: no display needed).

Every function draws one figure from plain data and writes it to a file, so any table of results can be
plotted the same way (``dexmove report``, and the evaluation suite's Tables 1-4):

* :func:`plot_success_bars` - success rates with Wilson 95 % intervals, grouped (e.g. method x yaw bin);
* :func:`plot_value_bars` - a mean value with an error bar per group (e.g. time by distance bin);
* :func:`plot_series` - lines over a numeric x (e.g. success against tactile noise sigma).

A *cell* is the mapping :func:`dexmove_app.evaluation.stats.summarize` makes per group:
``{"success_rate": float | None, "success_ci95": [lo, hi], "n": int, ...}``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # before pyplot: files only, never a window

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["FIGURE_FORMATS", "plot_series", "plot_success_bars", "plot_value_bars"]

FIGURE_FORMATS = ("png", "svg", "pdf")
"""File formats the plots can be written in."""


def _save(fig: Any, path: Path) -> Path:
    path = Path(path)
    if path.suffix.lstrip(".") not in FIGURE_FORMATS:
        raise ValueError(f"plot file {path}: the suffix must be one of {', '.join('.' + f for f in FIGURE_FORMATS)}")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _grouped_positions(n_groups: int, n_series: int, width: float = 0.8) -> tuple[np.ndarray, float]:
    """x offsets (n_series, n_groups) for grouped bars and the bar width."""
    bar_w = width / max(n_series, 1)
    base = np.arange(n_groups, dtype=float)
    offs = (np.arange(n_series) - (n_series - 1) / 2.0) * bar_w
    return base[None, :] + offs[:, None], bar_w


def plot_success_bars(table: Mapping[str, Mapping[str, Mapping[str, Any]]], path: Path, title: str = "",
                      xlabel: str = "", annotate_n: bool = True) -> Path:
    """Grouped bars of success rate (%) with Wilson 95 % error bars.

    ``table``: series name -> group label -> cell (``success_rate``, ``success_ci95``, ``n``). Groups are
    taken in first-seen order; a missing or empty cell leaves a gap. One series draws plain bars."""
    series = list(table)
    groups = list(dict.fromkeys(g for s in series for g in table[s]))
    if not groups:
        raise ValueError("plot_success_bars: no groups to plot")
    xs, bar_w = _grouped_positions(len(groups), len(series))
    fig, ax = plt.subplots(figsize=(max(5.0, 1.1 * len(groups) * max(1, len(series)) ** 0.5 + 2), 3.6))
    for si, name in enumerate(series):
        rates, lo_err, hi_err, ns = [], [], [], []
        for g in groups:
            cell = table[name].get(g)
            rate = None if cell is None else cell.get("success_rate")
            if rate is None:
                rates.append(np.nan)
                lo_err.append(0.0)
                hi_err.append(0.0)
                ns.append(0 if cell is None else int(cell.get("n", 0)))
                continue
            lo, hi = cell.get("success_ci95", (rate, rate))
            rates.append(100 * rate)
            lo_err.append(100 * max(rate - lo, 0.0))
            hi_err.append(100 * max(hi - rate, 0.0))
            ns.append(int(cell.get("n", 0)))
        ax.bar(xs[si], rates, bar_w * 0.95, yerr=[lo_err, hi_err], capsize=3, label=name if len(series) > 1 else None)
        if annotate_n:
            for x, r, up, n in zip(xs[si], rates, hi_err, ns, strict=True):
                ax.text(x, 2 if math.isnan(r) else r + up + 2, f"n={n}", ha="center", va="bottom", fontsize=7)
    ax.set_xticks(np.arange(len(groups)), groups, rotation=20 if max(map(len, groups)) > 10 else 0)
    ax.set_ylim(0, 115)
    ax.set_ylabel("success (%), 95 % Wilson CI")
    ax.set_xlabel(xlabel)
    ax.set_title(title)
    ax.grid(axis="y", alpha=0.3)
    if len(series) > 1:
        ax.legend(fontsize=8)
    return _save(fig, path)


def plot_value_bars(table: Mapping[str, Mapping[str, tuple[float | None, float | None, int]]], path: Path,
                    ylabel: str, title: str = "", xlabel: str = "") -> Path:
    """Grouped bars of a mean value with an error bar (e.g. the standard deviation).

    ``table``: series name -> group label -> ``(mean, err, n)``; ``mean`` None leaves a gap."""
    series = list(table)
    groups = list(dict.fromkeys(g for s in series for g in table[s]))
    if not groups:
        raise ValueError("plot_value_bars: no groups to plot")
    xs, bar_w = _grouped_positions(len(groups), len(series))
    fig, ax = plt.subplots(figsize=(max(5.0, 1.2 * len(groups) + 2), 3.6))
    top = 0.0
    for si, name in enumerate(series):
        means, errs, ns = [], [], []
        for g in groups:
            mean, err, n = table[name].get(g, (None, None, 0))
            means.append(np.nan if mean is None else mean)
            errs.append(0.0 if err is None or mean is None else err)
            ns.append(n)
        ax.bar(xs[si], means, bar_w * 0.95, yerr=errs, capsize=3, label=name if len(series) > 1 else None)
        finite = [m + e for m, e in zip(means, errs, strict=True) if not math.isnan(m)]
        top = max([top, *finite])
        for x, m, n in zip(xs[si], means, ns, strict=True):
            ax.text(x, 0 if math.isnan(m) else m, f"n={n}", ha="center", va="bottom", fontsize=7)
    ax.set_xticks(np.arange(len(groups)), groups)
    ax.set_ylim(0, top * 1.2 if top > 0 else 1.0)
    ax.set_ylabel(ylabel)
    ax.set_xlabel(xlabel)
    ax.set_title(title)
    ax.grid(axis="y", alpha=0.3)
    if len(series) > 1:
        ax.legend(fontsize=8)
    return _save(fig, path)


def plot_series(x: Sequence[float], series: Mapping[str, Sequence[float | None]], path: Path, xlabel: str,
                ylabel: str, title: str = "", bands: Mapping[str, tuple[Sequence[float], Sequence[float]]] | None = None,
                logy: bool = False) -> Path:
    """Lines over ``x``, one per series (None values are gaps); optional shaded ``bands`` (lo, hi) per series."""
    if not series:
        raise ValueError("plot_series: no series to plot")
    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    xv = np.asarray(x, dtype=float)
    for name, ys in series.items():
        if len(ys) != len(xv):
            raise ValueError(f"plot_series: series {name!r} has {len(ys)} values for {len(xv)} x values")
        yv = np.array([np.nan if y is None else y for y in ys], dtype=float)
        ax.plot(xv, yv, marker="o", label=name)
        if bands and name in bands:
            lo, hi = bands[name]
            ax.fill_between(xv, np.asarray(lo, dtype=float), np.asarray(hi, dtype=float), alpha=0.2)
    if logy:
        ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)

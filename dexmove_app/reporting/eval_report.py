"""``dexmove report``: tables and plots from the per-trial records of an evaluation.

Input: the JSON that ``dexmove eval --json`` prints (a report with a ``trials`` list) or the resumable
JSON Lines results file of ``dexmove eval --out`` (a header line, then one trial per line). Each trial
needs ``object``, ``success``, ``time_s``, ``distance_m`` and ``yaw_change_deg``; ``method`` groups the
trials when several methods are in one file.

Output (in ``out_dir``): ``success_per_object.png`` (success with Wilson 95 % intervals per object),
``success_by_yaw.png`` (by the initial yaw error bin, 0-30 / 30-60 / 60-90 deg, as in the paper's
Table 1), ``time_by_distance.png`` (mean time of the successful trials by pushing distance, 0-15 /
15-30 / 30-45 cm, as in Table 2), ``report.md`` (the same tables in Markdown) and ``tables.json``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from itertools import pairwise
from pathlib import Path
from typing import Any

from hardware.errors import ConfigError

from ..evaluation.stats import summarize, wilson_interval
from .plots import FIGURE_FORMATS, plot_success_bars, plot_value_bars

__all__ = ["DISTANCE_BINS_M", "REQUIRED_TRIAL_KEYS", "YAW_BINS_DEG", "EvalTables", "bin_label", "eval_tables",
           "load_trials", "markdown_table", "render_eval_report", "success_cell"]

YAW_BINS_DEG: tuple[float, ...] = (0.0, 30.0, 60.0, 90.0)
"""Edges of the initial yaw error bins (deg), paper Table 1."""
DISTANCE_BINS_M: tuple[float, ...] = (0.0, 0.15, 0.30, 0.45)
"""Edges of the pushing distance bins (m), paper Table 2."""
REQUIRED_TRIAL_KEYS = ("object", "success", "time_s", "distance_m", "yaw_change_deg")


def load_trials(path: str | Path) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """``(meta, trials)`` from an eval JSON report or a JSONL results file; ConfigError naming the problem."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"results file {path}: no such file (expected the output of `dexmove eval --json` "
                          "or a `dexmove eval --out` JSONL file)")
    text = path.read_text(encoding="utf-8")
    meta: dict[str, Any]
    try:
        doc = json.loads(text)
    except json.JSONDecodeError:
        doc = None
    if isinstance(doc, dict):
        if not isinstance(doc.get("trials"), list):
            raise ConfigError(f"results file {path}: no 'trials' list (keys: {', '.join(sorted(doc)) or 'none'}); "
                              "write it with `dexmove eval --json > FILE`")
        meta = {k: v for k, v in doc.items() if k != "trials"}
        trials = doc["trials"]
    elif doc is not None:
        raise ConfigError(f"results file {path}: expected a JSON object with 'trials', got {type(doc).__name__}")
    else:  # JSON Lines: header + trials
        meta, trials = {}, []
        for n, line in enumerate(text.splitlines(), start=1):
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
            except json.JSONDecodeError as e:
                raise ConfigError(f"results file {path}, line {n}: not JSON ({e.msg})") from None
            if not isinstance(rec, dict):
                raise ConfigError(f"results file {path}, line {n}: expected an object, got {type(rec).__name__}")
            if rec.get("kind") == "header":
                meta = dict(rec.get("config", {}))
            elif rec.get("kind") == "trial":
                trials.append({k: v for k, v in rec.items() if k != "kind"})
    if not trials:
        raise ConfigError(f"results file {path}: no trials to report")
    for i, t in enumerate(trials):
        missing = [k for k in REQUIRED_TRIAL_KEYS if k not in t]
        if missing:
            raise ConfigError(f"results file {path}: trial {i} ({t.get('key', '?')}) lacks {', '.join(missing)}; "
                              f"every trial needs {', '.join(REQUIRED_TRIAL_KEYS)}")
        if not isinstance(t["success"], bool):
            raise ConfigError(f"results file {path}: trial {i} 'success' must be true or false, got {t['success']!r}")
    return meta, trials


def success_cell(trials: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """``{success_rate, success_ci95, successes, n, mean_time_s, std_time_s}`` of some trials."""
    n = len(trials)
    k = sum(1 for t in trials if t["success"])
    times = [float(t["time_s"]) for t in trials if t["success"] and t.get("time_s") is not None]
    lo, hi = wilson_interval(k, n)
    mean = sum(times) / len(times) if times else None
    std = math.sqrt(sum((x - mean) ** 2 for x in times) / len(times)) if mean is not None else None
    return {"success_rate": round(k / n, 4) if n else None, "success_ci95": [round(lo, 4), round(hi, 4)],
            "successes": k, "n": n, "mean_time_s": None if mean is None else round(mean, 3),
            "std_time_s": None if std is None else round(std, 3)}


def bin_label(lo: float, hi: float, scale: float = 1.0, unit: str = "") -> str:
    return f"{lo * scale:g}-{hi * scale:g}{unit}"


def _bins(trials: Iterable[Mapping[str, Any]], key: str, edges: Sequence[float], scale: float,
          unit: str) -> dict[str, dict[str, Any]]:
    """Group trials into [e_i, e_i+1) bins of ``key`` (the last bin includes its upper edge; values beyond
    go to a ``>last`` bin, values below the first edge to ``<first``)."""
    rows = list(trials)
    out: dict[str, list[Mapping[str, Any]]] = {bin_label(a, b, scale, unit): [] for a, b in pairwise(edges)}
    below, above = f"<{edges[0] * scale:g}{unit}", f">{edges[-1] * scale:g}{unit}"
    for t in rows:
        v = float(t[key])
        if v < edges[0]:
            out.setdefault(below, []).append(t)
            continue
        for a, b in pairwise(edges):
            if a <= v < b or (b == edges[-1] and v == b):
                out[bin_label(a, b, scale, unit)].append(t)
                break
        else:
            out.setdefault(above, []).append(t)
    return {label: success_cell(ts) for label, ts in out.items()}


@dataclass
class EvalTables:
    """The report's tables: per method, per object / yaw bin / distance bin -> cell; overall per method."""

    methods: list[str]
    overall: dict[str, dict[str, Any]] = field(default_factory=dict)
    per_object: dict[str, dict[str, dict[str, Any]]] = field(default_factory=dict)
    by_yaw: dict[str, dict[str, dict[str, Any]]] = field(default_factory=dict)
    by_distance: dict[str, dict[str, dict[str, Any]]] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {"methods": self.methods, "overall": self.overall, "per_object": self.per_object,
                "by_yaw_deg": self.by_yaw, "by_distance_cm": self.by_distance}


def eval_tables(trials: Sequence[Mapping[str, Any]], meta: Mapping[str, Any] | None = None,
                yaw_bins_deg: Sequence[float] = YAW_BINS_DEG,
                distance_bins_m: Sequence[float] = DISTANCE_BINS_M) -> EvalTables:
    """Aggregate trials per method (``trial["method"]``, else ``meta["method"]``, else "method")."""
    default = str((meta or {}).get("method", "method"))
    methods = list(dict.fromkeys(str(t.get("method", default)) for t in trials))
    tables = EvalTables(methods)
    for m in methods:
        rows = [t for t in trials if str(t.get("method", default)) == m]
        s = summarize(rows)
        tables.overall[m] = {k: v for k, v in s.items() if k != "per_object"}
        names = list(dict.fromkeys(t["object"] for t in rows))
        tables.per_object[m] = {name: success_cell([t for t in rows if t["object"] == name]) for name in names}
        tables.by_yaw[m] = _bins(rows, "yaw_change_deg", yaw_bins_deg, 1.0, " deg")
        tables.by_distance[m] = _bins(rows, "distance_m", distance_bins_m, 100.0, " cm")
    return tables


def _pct(cell: Mapping[str, Any]) -> str:
    if cell.get("success_rate") is None:
        return "no trials"
    lo, hi = cell["success_ci95"]
    return f"{100 * cell['success_rate']:.0f}% [{100 * lo:.0f}, {100 * hi:.0f}] ({cell['successes']}/{cell['n']})"


def _time(cell: Mapping[str, Any]) -> str:
    if cell.get("mean_time_s") is None:
        return f"- (0 of {cell['n']} succeeded)" if cell.get("n") else "no trials"
    return f"{cell['mean_time_s']:.1f} ± {cell['std_time_s']:.1f} s (n={cell['successes']})"


def markdown_table(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A GitHub Markdown table."""
    lines = ["| " + " | ".join(map(str, headers)) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    lines += ["| " + " | ".join(map(str, r)) + " |" for r in rows]
    return "\n".join(lines)


def _grid(table: Mapping[str, Mapping[str, Mapping[str, Any]]], fmt: Any, first: str) -> str:
    methods = list(table)
    groups = list(dict.fromkeys(g for m in methods for g in table[m]))
    rows = [[g, *[fmt(table[m][g]) if g in table[m] else "-" for m in methods]] for g in groups]
    return markdown_table([first, *methods], rows)


def render_eval_report(results: str | Path, out_dir: str | Path, fmt: str = "png") -> dict[str, Any]:
    """Write the plots, ``report.md`` and ``tables.json`` for ``results`` into ``out_dir``.

    Returns ``{"files": [paths], "tables": EvalTables.to_dict(), "n": trials}``."""
    if fmt not in FIGURE_FORMATS:
        raise ConfigError(f"--format {fmt!r}: expected one of {', '.join(FIGURE_FORMATS)}")
    meta, trials = load_trials(results)
    tables = eval_tables(trials, meta)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out}: exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    where = f"friction {meta['friction']}" if meta.get("friction") else f"scene {meta.get('scene', '?')}"
    files = [
        plot_success_bars(tables.per_object, out / f"success_per_object.{fmt}", f"Success per object ({where})",
                          "object"),
        plot_success_bars(tables.by_yaw, out / f"success_by_yaw.{fmt}", "Success by initial yaw error", "yaw error bin"),
        plot_value_bars({m: {g: (c["mean_time_s"], c["std_time_s"], c["successes"]) for g, c in t.items()}
                         for m, t in tables.by_distance.items()}, out / f"time_by_distance.{fmt}",
                        "mean time of successful trials (s), ± std", "Execution time by pushing distance",
                        "distance bin"),
    ]
    md = [f"# Evaluation report: {', '.join(tables.methods)} ({where})", "",
          f"Source: `{results}`; {len(trials)} trials; success rule {meta.get('success_rule', '?')}, "
          f"seed {meta.get('seed', '?')}. Success: rate [Wilson 95 % interval] (successes/trials).", "",
          "## Overall", "", _grid({m: {"all": c} for m, c in tables.overall.items()}, _pct, ""), "",
          "## Success per object", "", _grid(tables.per_object, _pct, "object"), "",
          "## Success by initial yaw error (paper Table 1 bins)", "", _grid(tables.by_yaw, _pct, "yaw error"), "",
          "## Mean time of successful trials by distance (paper Table 2 bins)", "",
          _grid(tables.by_distance, _time, "distance"), "",
          *[f"![{p.stem}]({p.name})" for p in files], ""]
    (out / "report.md").write_text("\n".join(md), encoding="utf-8")
    (out / "tables.json").write_text(json.dumps(tables.to_dict(), indent=2), encoding="utf-8")
    return {"files": [str(p) for p in [*files, out / "report.md", out / "tables.json"]],
            "tables": tables.to_dict(), "n": len(trials)}

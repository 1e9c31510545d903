"""The suite report: Markdown tables of our numbers beside the paper's, comparisons generated from the
numbers, plots and the raw JSON, all rendered from a suite result (:func:`~.suite_tables.run_suite`'s
dict, or the ``suite.json`` it was saved as).

A cell of ours is *consistent* with the paper when the paper's figure lies inside our Wilson 95 %
interval, *below* / *above* when our whole interval is below / above it. Mean times have no interval
here: they are compared as a ratio. Every sentence about agreement is computed from the numbers in the
result; the only fixed text says what the simulation models.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from . import paper_numbers as P
from .stats import wilson_interval
from .suite_tables import DISTANCE_BINS_M, NOISE_SIGMAS, POSE_ESTIMATES, YAW_BINS_DEG, _bin_label

__all__ = ["compare", "find_cells", "render_markdown", "write_report"]

YAW_BINS = [_bin_label(lo, hi) for lo, hi in YAW_BINS_DEG]
DIST_BINS = [_bin_label(lo, hi, 100) for lo, hi in DISTANCE_BINS_M]
PAPER_DIST_BINS = dict(zip(DIST_BINS, ("0-15", "15-30", "30-45"), strict=True))
"""Our distance bins -> the paper's (our first bin starts at the benchmark's 5 cm minimum)."""


def find_cells(result: dict[str, Any], table: str, **labels: Any) -> list[dict[str, Any]]:
    """Cells of ``table`` whose labels match ``labels``."""
    return [c for c in result["cells"] if c["table"] == table and all(c.get(k) == v for k, v in labels.items())]


def _one(result: dict[str, Any], table: str, **labels: Any) -> dict[str, Any] | None:
    found = find_cells(result, table, **labels)
    return found[0] if found else None


def _methods(result: dict[str, Any], table: str) -> list[str]:
    return list(dict.fromkeys(c["method"] for c in result["cells"] if c["table"] == table))


def _objects(result: dict[str, Any], table: str, **labels: Any) -> list[str]:
    return list(dict.fromkeys(c["object"] for c in find_cells(result, table, **labels) if "object" in c))


def fmt_success(cell: dict[str, Any] | None) -> str:
    if cell is None:
        return "-"
    if cell.get("unavailable"):
        return "n/a"
    lo, hi = cell["success_ci95"]
    return f"{100 * cell['success_rate']:.1f} ({cell['successes']}/{cell['n']}; {100 * lo:.0f}-{100 * hi:.0f})"


def fmt_time(cell: dict[str, Any] | None) -> str:
    if cell is None:
        return "-"
    if cell.get("unavailable"):
        return "n/a"
    t = cell.get("mean_time_s")
    return "no success" if t is None else f"{t:.1f} ({cell['successes']}/{cell['n']})"


def compare(cell: dict[str, Any] | None, paper_pct: float | None) -> str | None:
    """``consistent`` / ``below`` / ``above`` (our 95 % interval against the paper's %), None if either is missing."""
    if cell is None or paper_pct is None or cell.get("unavailable") or not cell.get("n"):
        return None
    lo, hi = (100 * v for v in cell["success_ci95"])
    return "consistent" if lo <= paper_pct <= hi else ("below" if hi < paper_pct else "above")


def _md_table(header: list[str], rows: Iterable[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _tally(pairs: list[tuple[str, str | None]]) -> str:
    """Sentence summarising (where, verdict) pairs."""
    judged = [(w, v) for w, v in pairs if v is not None]
    if not judged:
        return "No cell can be compared (ours or the paper's figure is missing)."
    cons = [w for w, v in judged if v == "consistent"]
    below = [w for w, v in judged if v == "below"]
    above = [w for w, v in judged if v == "above"]
    parts = [f"{len(cons)} of {len(judged)} compared cells are consistent with the paper (its figure inside our "
             f"95 % interval)"]
    if below:
        parts.append(f"simulation is below the paper in {len(below)}: {', '.join(below)}")
    if above:
        parts.append(f"above it in {len(above)}: {', '.join(above)}")
    return "; ".join(parts) + "."


def _rate(cells: list[dict[str, Any] | None]) -> float | None:
    cs = [c for c in cells if c and not c.get("unavailable") and c.get("n")]
    n = sum(c["n"] for c in cs)
    return 100.0 * sum(c["successes"] for c in cs) / n if n else None


def _mean_time(cells: list[dict[str, Any] | None]) -> float | None:
    """Mean time of the successes over cells (each cell's mean weighted by its successes)."""
    cs = [c for c in cells if c and not c.get("unavailable") and c.get("mean_time_s") is not None]
    k = sum(c["successes"] for c in cs)
    return sum(c["mean_time_s"] * c["successes"] for c in cs) / k if k else None


def _section_table1(result: dict[str, Any]) -> list[str]:
    out = ["## Table 1: success (%) by yaw change and friction", ""]
    cols = [(f, b) for b in YAW_BINS for f in ("A", "B")]
    header = ["method", *[f"{b} deg, Fric. {f}" for f, b in cols]]
    rows, pairs, notes = [], [], []
    for m in _methods(result, "table1"):
        cells = {(f, b): _one(result, "table1", method=m, friction=f, bin=b) for f, b in cols}
        rows.append([f"**{m}** (sim)", *[fmt_success(cells[k]) for k in cols]])
        for paper_row in P.PAPER_ROWS.get(m, ()):
            if paper_row in P.TABLE1:
                rows.append([f"{paper_row} (paper)", *[f"{P.TABLE1[paper_row][k]:.1f}" for k in cols]])
                pairs += [(f"{m} vs {paper_row} {b} deg Fric. {f}", compare(cells[f, b], P.TABLE1[paper_row][f, b]))
                          for f, b in cols]
                a, bb = _rate([cells[k] for k in cols if k[0] == "A"]), _rate([cells[k] for k in cols if k[0] == "B"])
                pa = sum(P.TABLE1[paper_row][k] for k in cols if k[0] == "A") / 3
                pb = sum(P.TABLE1[paper_row][k] for k in cols if k[0] == "B") / 3
                if a is not None and bb is not None:
                    notes.append(f"- {m}: Fric. B - Fric. A = {bb - a:+.1f} points in simulation "
                                 f"({a:.1f} -> {bb:.1f} %); the paper's {paper_row}: {pb - pa:+.1f} points.")
        first, last = _rate([cells["A", YAW_BINS[0]], cells["B", YAW_BINS[0]]]), \
            _rate([cells["A", YAW_BINS[-1]], cells["B", YAW_BINS[-1]]])
        if first is not None and last is not None:
            notes.append(f"- {m}: from the smallest to the largest yaw bin success goes {first:.1f} -> {last:.1f} % "
                         f"({'falls' if last < first - 1e-9 else 'rises' if last > first + 1e-9 else 'unchanged'}).")
        if cells[cols[0]] and cells[cols[0]].get("unavailable"):
            notes.append(f"- {m}: not run ({cells[cols[0]]['unavailable']}).")
    out += [_md_table(header, rows), "", "Cells: success % (successes/trials; Wilson 95 % interval).", ""]
    out += notes + ["", "**Agreement.** " + _tally(pairs), ""]
    return out


def _section_table2(result: dict[str, Any]) -> list[str]:
    out = ["## Table 2: mean execution time (s) of successful trials by pushing distance", ""]
    header = ["method", *[f"{b} cm" for b in DIST_BINS]]
    rows, notes = [], []
    for m in _methods(result, "table2"):
        cells = {b: _one(result, "table2", method=m, bin=b) for b in DIST_BINS}
        rows.append([f"**{m}** (sim)", *[fmt_time(cells[b]) for b in DIST_BINS]])
        for paper_row in P.PAPER_ROWS.get(m, ()):
            if paper_row in P.TABLE2:
                rows.append([f"{paper_row} (paper)", *[f"{P.TABLE2[paper_row][PAPER_DIST_BINS[b]]:.1f}"
                                                       for b in DIST_BINS]])
                ratios = [cells[b]["mean_time_s"] / P.TABLE2[paper_row][PAPER_DIST_BINS[b]] for b in DIST_BINS
                          if cells[b] and cells[b].get("mean_time_s") is not None]
                if ratios:
                    notes.append(f"- {m} vs {paper_row}: simulated times are {min(ratios):.2f}-{max(ratios):.2f} x "
                                 f"the paper's over {len(ratios)} bin(s).")
        times = [cells[b]["mean_time_s"] for b in DIST_BINS if cells[b] and cells[b].get("mean_time_s") is not None]
        if len(times) == len(DIST_BINS):
            mono = all(a <= b for a, b in zip(times, times[1:], strict=False))
            notes.append(f"- {m}: time {'grows' if mono else 'does not grow monotonically'} with distance "
                         f"({' -> '.join(f'{t:.1f}' for t in times)} s; the paper's rows all grow).")
    out += [_md_table(header, rows), "", "Cells: mean time in s (successful trials/trials); time from first "
            "contact to the end, as in the paper.", ""] + notes + [""]
    return out


def _section_table3(result: dict[str, Any]) -> list[str]:
    out = ["## Table 3: success (%) per object, ablations against DexMove", ""]
    objects = _objects(result, "table3")
    header = ["method", *objects]
    rows, pairs, notes = [], [], []
    methods = _methods(result, "table3")
    for m in methods:
        cells = {o: _one(result, "table3", method=m, object=o) for o in objects}
        rows.append([f"**{m}** (sim)", *[fmt_success(cells[o]) for o in objects]])
        for paper_row in P.PAPER_ROWS.get(m, ()):
            if paper_row in P.TABLE3:
                rows.append([f"{paper_row} (paper)", *[f"{P.TABLE3[paper_row][o]:.1f}" if o in P.TABLE3[paper_row]
                                                       else "-" for o in objects]])
                pairs += [(f"{m} {o}", compare(cells[o], P.TABLE3[paper_row].get(o))) for o in objects]
    ran = [o for o in objects if (d := _one(result, "table3", method="dexmove", object=o)) and not d.get("unavailable")]
    if ran and len(methods) > 1:
        for o in ran:
            d = _one(result, "table3", method="dexmove", object=o)
            ahead = [m for m in methods if m != "dexmove" and (c := _one(result, "table3", method=m, object=o))
                     and not c.get("unavailable") and c["success_rate"] >= d["success_rate"]]
            if ahead:
                notes.append(f"- {o}: dexmove ({100 * d['success_rate']:.1f} %) is not ahead of {', '.join(ahead)}.")
        if not notes:
            notes.append("- dexmove is ahead of every other method that ran, on every object.")
    out += [_md_table(header, rows), ""] + notes + ["", "**Agreement.** " + _tally(pairs), ""]
    return out


def _section_table4(result: dict[str, Any]) -> list[str]:
    out = ["## Table 4: tactile noise sigma on the normalised field V", ""]
    mse = result.get("tafonet_mse") or {"available": False, "reason": "not computed"}
    objects = _objects(result, "table4")
    methods = _methods(result, "table4")
    header = ["sigma"]
    for o in objects:
        header += [f"Err-MSE {o} (sim)", f"Err-MSE {o} (paper)"]
        header += [f"SR {o} {m} (sim)" for m in methods] + [f"SR {o} (paper)"]
    rows, pairs = [], []
    for s in NOISE_SIGMAS:
        row = [f"{s:g}"]
        for o in objects:
            paper = P.TABLE4.get(o, {}).get(s)
            rec = next((r for r in (mse.get("per_object", {}).get(o) or {}).get("rows", []) if r["sigma"] == s), None)
            row += [f"{rec['force_mse']:.4f}" if rec else "n/a", f"{paper[0]:.4f}" if paper else "-"]
            for m in methods:
                c = _one(result, "table4", method=m, object=o, sigma=s)
                row.append(fmt_success(c))
                if m == "dexmove":
                    pairs.append((f"{o} sigma {s:g}", compare(c, paper[1] if paper else None)))
            row.append(f"{paper[1]:.1f}" if paper else "-")
        rows.append(row)
    out += [_md_table(header, rows), ""]
    if not mse.get("available"):
        out.append(f"Err-MSE unavailable: {mse.get('reason')}.")
    else:
        out.append("Err-MSE: TaFo-Net's force prediction on held-out dataset windows with noisy histories against the "
                   "clean future force, ((G_pred - G) / 3 mm)^2 (`suite_tafo`); the paper does not state its unit.")
        for o, e in mse.get("per_object", {}).items():
            if e.get("reason"):
                out.append(f"- {o}: {e['reason']}.")
            elif e["rows"]:
                vals = [r["force_mse"] for r in e["rows"]]
                mono = all(a <= b + 1e-12 for a, b in zip(vals, vals[1:], strict=False))
                ratios = [r["force_mse"] / P.TABLE4[o][r["sigma"]][0] for r in e["rows"]
                          if o in P.TABLE4 and r["sigma"] in P.TABLE4[o]]
                paper = (f"; the paper: {P.TABLE4[o][0.0][0]:.4f} -> {P.TABLE4[o][0.4][0]:.4f}; ours is "
                         f"{min(ratios):.2f}-{max(ratios):.2f} x the paper's" if ratios else "")
                out.append(f"- {o}: {e['windows']} windows from {e['episodes']} episodes; the error "
                           f"{'grows' if mono else 'does not grow monotonically'} with sigma "
                           f"({vals[0]:.4f} -> {vals[-1]:.4f}{paper}).")
    for m in methods:
        for o in objects:
            rates = [_rate([_one(result, "table4", method=m, object=o, sigma=s)]) for s in NOISE_SIGMAS]
            if all(r is not None for r in rates):
                out.append(f"- {m}, {o}: success {' -> '.join(f'{r:.0f}' for r in rates)} % over sigma "
                           f"{', '.join(f'{s:g}' for s in NOISE_SIGMAS)}.")
    out += ["", "**Agreement (success, dexmove).** " + _tally(pairs), ""]
    return out


def _section_robustness(result: dict[str, Any]) -> list[str]:
    out = ["## Robustness (Sec. 5.3)", ""]
    methods = _methods(result, "robustness")
    headline = result.get("config", {}).get("perception", "model")
    other = "model" if headline == "camera" else "camera"
    for study, conds, title in (("uneven_surface", ("flat", "uneven"), "Uneven surface (loose shims under the object)"),
                                ("pose_estimates", POSE_ESTIMATES, "Pose estimates: ArUco markers, a markerless "
                                                                   "tracker, the exact state"),
                                ("perception", (headline, other), "Perception: the depth cameras' fused clouds and "
                                                                  "the exact scene-model clouds")):
        objects = _objects(result, "robustness", study=study)
        if not objects:
            continue
        conds = tuple(c for c in conds if find_cells(result, "robustness", study=study, condition=c)) or conds
        out += [f"### {title}", ""]
        header = ["method", "condition", *objects]
        rows, notes, pairs = [], [], []
        for m in methods:
            for cond in conds:
                cells = {o: _one(result, "robustness", study=study, condition=cond, method=m, object=o) for o in objects}
                rows.append([f"**{m}**", cond, *[fmt_success(cells[o]) for o in objects]])
                if study == "pose_estimates" and cond == "markerless" and m == "dexmove":
                    pairs += [(o, compare(cells[o], P.MARKERLESS.get(o))) for o in objects]
            base = [_one(result, "robustness", study=study, condition=conds[0], method=m, object=o) for o in objects]
            for c in conds[1:]:
                var = [_one(result, "robustness", study=study, condition=c, method=m, object=o) for o in objects]
                rb, rv = _rate(base), _rate(var)
                if rb is not None and rv is not None:
                    tb, tv = _mean_time(base), _mean_time(var)
                    times = f"; mean time of the successes {tb:.1f} -> {tv:.1f} s" if tb and tv else ""
                    notes.append(f"- {m}: {c} - {conds[0]} = {rv - rb:+.1f} points ({rb:.1f} -> {rv:.1f} %) over "
                                 f"{', '.join(objects)}{times}.")
        if study == "pose_estimates":
            rows.append(["DexMove (paper, FoundationPose)", "markerless",
                         *[f"{P.MARKERLESS[o]:.1f}" if o in P.MARKERLESS else "-" for o in objects]])
        out += [_md_table(header, rows), ""] + notes
        if study == "uneven_surface":
            out.append(f"- The paper: {P.UNEVEN_NOTE}.")
        elif study == "perception":
            out.append("- camera: three simulated depth cameras, segmentation masks, multi-view fusion (as on the "
                       "robot); model: points on the object's scene model at its tracked pose, privileged. The "
                       f"other tables ran with {headline} perception.")
        else:
            cfg = result.get("config", {})
            if "markerless_dropout_prob" in cfg:  # a suite run before the tracker models
                out.append(f"- Emulated tracker: position noise {cfg.get('markerless_position_noise_m')} m, yaw noise "
                           f"{cfg.get('markerless_yaw_noise_rad')} rad per read, a read lost with probability "
                           f"{cfg.get('markerless_dropout_prob')}, independent of occlusion.")
            else:
                out.append("- aruco: markers on the objects seen by the three cameras, lost while the hand, the arm "
                           "or another object hides them (ray-cast from the views), pose noise from corner errors "
                           "and camera calibration; markerless: a pose while enough of the object is in view, "
                           "3 mm / 1.5 deg noise; exact: the simulator state (`hardware/sim/tracker_model.py`). "
                           "The paper's markerless tracker is FoundationPose on one camera.")
            if pairs:
                out.append("- **Agreement (dexmove, markerless).** " + _tally(pairs))
        out.append("")
    return out


MODEL_NOTES = [
    "## What the simulation models (and does not)",
    "",
    "- Physics: MuJoCo, rigid objects, uniform Coulomb friction per surface patch (Fric. B: the builtin scene "
    "`fric_b`'s tape strips); real tape, cloth and mesh friction vary within a patch.",
    "- Tactile noise (Table 4): `SimRigSettings.tactile_noise_std` is Gaussian noise on each channel of the "
    "normalised field V, clipped to the channel ranges, as in Sec. 5.4; the indentation G that the skill also "
    "reads (`TactileReading.depth_m`) is not affected by it (G has its own `depth_noise_m`, left at 0).",
    "- Uneven surface: 1-2 loose plates 3-8 mm thick under parts of the object's footprint "
    "(`hardware.scene.variants`); the paper stacked real objects of unstated size.",
    "- Pose estimates: the simulator's pose with Gaussian noise and random lost reads; no occlusion model.",
    "- `single_contact_push` stands in for the paper's DyWA and CORN (gripper policies); it plans on the "
    "scene's exact geometry.",
    "",
]


def _perception_words(perception: str) -> str:
    return "camera (three simulated depth cameras with RealSense-like errors, masks, fusion)" if perception == "camera" else \
        "model (privileged: exact scene-model clouds)"


def render_markdown(result: dict[str, Any]) -> str:
    """The report as Markdown (see the module docstring)."""
    cfg = result.get("config", {})
    timing = result.get("timing", {})
    lines = ["# DexMove evaluation suite (simulation)", "",
             f"Suite `{cfg.get('table')}`, {cfg.get('trials')} trials per cell, seed {cfg.get('seed')}, success rule "
             f"`{cfg.get('success_rule')}`. {timing.get('trials')} trials in {len(result.get('runs', {}))} distinct "
             f"runs; this invocation simulated {timing.get('trials_run_now')} of them in {timing.get('wall_s')} s wall "
             f"with {timing.get('workers')} worker(s) and read {timing.get('resumed_trials', 0)} back from its results "
             f"directory. Per trial, as recorded when it ran: {timing.get('mean_trial_wall_s')} s wall, "
             f"{timing.get('mean_trial_sim_s')} s simulated. The skill perceived the objects by "
             f"{_perception_words(cfg.get('perception', 'model'))}.",
             "", f"Paper figures: {P.CITATION}. Our cells: simulated, the same seeded initial and target poses for "
             "every method.", ""]
    n = cfg.get("trials")
    if isinstance(n, int) and n < 30:
        lo, hi = wilson_interval(n // 2, n)
        lines += [f"With {n} trial(s) per cell the 95 % intervals are wide (at {n // 2}/{n} successes: "
                  f"{100 * lo:.0f}-{100 * hi:.0f} %), and a cell's trials cover only some of its objects when it has "
                  "fewer trials than objects; the paper's cells have 30.", ""]
    for m, why in (result.get("unavailable") or {}).items():
        lines.append(f"- **{m} not run**: {why}")
    if result.get("unavailable"):
        lines.append("")
    sections = {"table1": _section_table1, "table2": _section_table2, "table3": _section_table3,
                "table4": _section_table4, "robustness": _section_robustness}
    for t in result.get("tables", []):
        lines += sections[t](result)
    lines += MODEL_NOTES
    return "\n".join(lines) + "\n"


def write_report(result: dict[str, Any], out_dir: str | Path, plots: bool = True) -> dict[str, str]:
    """Write ``report.md``, ``suite.json`` (the raw result) and the plots into ``out_dir``; their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files: dict[str, str] = {}
    (out / "suite.json").write_text(json.dumps(result, indent=1, allow_nan=False))
    files["json"] = str(out / "suite.json")
    text = render_markdown(result)
    if plots:
        from .suite_plots import write_plots  # lazy: matplotlib loads only when a plot is drawn

        made = write_plots(result, out)
        files.update(made)
        if made:
            text += "\n## Plots\n\n" + "\n".join(f"![{k}]({Path(v).name})" for k, v in made.items()) + "\n"
    (out / "report.md").write_text(text)
    files["report"] = str(out / "report.md")
    return files

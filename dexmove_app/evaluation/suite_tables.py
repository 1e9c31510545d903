"""The suite's tables as cells (paper Sec. 5.1-5.4), and the suite entry point :func:`run_suite`.

| table | cells | paper |
|---|---|---|
| ``table1`` | yaw change 0-30 / 30-60 / 60-90 deg x Fric. A / B x method, all objects | Tab. 1, success |
| ``table2`` | distance 5-15 / 15-30 / 30-45 cm x method, Fric. A, all objects | Tab. 2, mean time of successes |
| ``table3`` | object x method (ablations and ``dexmove``), Fric. A | Tab. 3, success |
| ``table4`` | tactile noise sigma x {book, large can}, ``dexmove``; TaFo-Net force MSE offline | Tab. 4 |
| ``robustness`` | {flat, uneven} x {book, large can, lego}; {aruco, markerless, exact tracker} x objects; {camera, model perception} x objects | Sec. 5.3 |

Trials of a cell are drawn with yaw change 0-90 deg and distance 5-45 cm (issue 6) unless the cell is a
bin of one of them. ``SuiteConfig.methods`` / ``objects`` replace every table's own lists.
"""

from __future__ import annotations

from typing import Any

from hardware.errors import ConfigError
from hardware.rig import PERCEPTIONS
from hardware.sim import TrackerModel

from .backend import SkillBackend
from .suite import SUITE_TABLES, Cell, RunSpec, SuiteConfig, run_cells
from .trials import TrialConfig

__all__ = ["DEFAULT_METHODS", "DISTANCE_BINS_M", "NOISE_SIGMAS", "YAW_BINS_DEG", "build_cells", "run_suite"]

YAW_BINS_DEG: tuple[tuple[float, float], ...] = ((0.0, 30.0), (30.0, 60.0), (60.0, 90.0))
DISTANCE_BINS_M: tuple[tuple[float, float], ...] = ((0.05, 0.15), (0.15, 0.30), (0.30, 0.45))
"""The paper's 0-15 / 15-30 / 30-45 cm; the first starts at the benchmark's 5 cm minimum move."""
NOISE_SIGMAS: tuple[float, ...] = (0.0, 0.05, 0.1, 0.2, 0.4)
ALL_OBJECTS = ("lego", "keyboard", "mouse", "book", "large can", "small can")
TABLE4_OBJECTS = ("book", "large can")
UNEVEN_OBJECTS = ("book", "large can", "lego")
POSE_ESTIMATES: tuple[TrackerModel, ...] = ("aruco", "markerless", "exact")
"""The robustness study's trackers: the headline's ArUco markers first, a markerless tracker, the exact state."""
DEFAULT_METHODS: dict[str, tuple[str, ...]] = {
    "table1": ("dexmove", "open_loop", "single_contact_push"),
    "table2": ("dexmove", "single_contact_push"),
    "table3": ("wrist_only", "no_cross_finger", "no_shear", "heuristic_force", "dexmove"),
    "table4": ("dexmove",),
    "robustness": ("dexmove",),
}


def _bin_label(lo: float, hi: float, scale: float = 1.0) -> str:
    return f"{lo * scale:g}-{hi * scale:g}"


def build_cells(table: str, cfg: SuiteConfig) -> list[Cell]:
    """The cells of ``table`` (one of :data:`~.suite.SUITE_TABLES`, or ``all``)."""
    if table == "all":
        return [c for t in SUITE_TABLES for c in build_cells(t, cfg)]
    if table not in SUITE_TABLES:
        raise ConfigError(f"unknown suite table {table!r}; choose from {[*SUITE_TABLES, 'all']}")
    methods = cfg.methods or DEFAULT_METHODS[table]
    common = dict(seed=cfg.seed, success_rule=cfg.success_rule, timeout_s=cfg.timeout_s, perception=cfg.perception)

    def objs(default: tuple[str, ...]) -> tuple[str, ...]:
        return tuple(cfg.objects) if cfg.objects else default

    cells: list[Cell] = []
    def rotate(k: int, objects: tuple[str, ...]) -> int:  # bin k's left-over trials go to the next objects
        return (k * (cfg.trials % len(objects))) % len(objects)

    if table == "table1":
        for fric in ("A", "B"):
            for k, (lo, hi) in enumerate(YAW_BINS_DEG):
                for m in methods:
                    run = RunSpec(m, objs(ALL_OBJECTS), cfg.trials, friction=fric, **common,
                                  trial=TrialConfig(min_yaw_change_deg=lo, max_yaw_change_deg=hi),
                                  rotate=rotate(k, objs(ALL_OBJECTS)))
                    cells.append(Cell(table, (("friction", fric), ("bin", _bin_label(lo, hi))), run))
    elif table == "table2":
        for k, (lo, hi) in enumerate(DISTANCE_BINS_M):
            for m in methods:
                run = RunSpec(m, objs(ALL_OBJECTS), cfg.trials, **common,
                              trial=TrialConfig(min_distance_m=lo, max_distance_m=hi), rotate=rotate(k, objs(ALL_OBJECTS)))
                cells.append(Cell(table, (("bin", _bin_label(lo, hi, 100)),), run))
    elif table == "table3":
        for o in objs(ALL_OBJECTS):
            for m in methods:
                cells.append(Cell(table, (("object", o),), RunSpec(m, (o,), cfg.trials, **common)))
    elif table == "table4":
        for sigma in NOISE_SIGMAS:
            for o in objs(TABLE4_OBJECTS):
                for m in methods:
                    cells.append(Cell(table, (("sigma", sigma), ("object", o)),
                                      RunSpec(m, (o,), cfg.trials, tactile_noise_std=sigma, **common)))
    else:  # robustness
        for surface in ("flat", "uneven"):
            for o in objs(UNEVEN_OBJECTS):
                for m in methods:
                    run = RunSpec(m, (o,), cfg.trials, surface=surface, shims=cfg.shims if surface == "uneven" else None,
                                  **common)
                    cells.append(Cell(table, (("study", "uneven_surface"), ("condition", surface), ("object", o)), run))
        for tracker in POSE_ESTIMATES:  # the headline's (ArUco) first; its cells share the headline's runs
            for o in objs(ALL_OBJECTS):
                for m in methods:
                    run = RunSpec(m, (o,), cfg.trials, **common, tracker=tracker)
                    cells.append(Cell(table, (("study", "pose_estimates"), ("condition", tracker), ("object", o)), run))
        for seen in (cfg.perception, *(p for p in PERCEPTIONS if p != cfg.perception)):  # the headline's first
            for o in objs(ALL_OBJECTS):
                for m in methods:
                    run = RunSpec(m, (o,), cfg.trials, **{**common, "perception": seen})
                    cells.append(Cell(table, (("study", "perception"), ("condition", seen), ("object", o)), run))
    return cells


def plan(table: str, cfg: SuiteConfig, s_per_trial: float | None = None, workers: int = 1) -> dict[str, Any]:
    """Cells, distinct runs and trials to simulate per table (shared runs counted once overall); with a
    measured ``s_per_trial`` (wall seconds of one trial on one worker) the estimated wall time."""
    cells = build_cells(table, cfg)
    per_table: dict[str, dict[str, int]] = {}
    seen: set[str] = set()
    for c in cells:
        t = per_table.setdefault(c.table, {"cells": 0, "trials": 0, "new_trials": 0})
        t["cells"] += 1
        t["trials"] += c.run.trials
        if c.run.run_id not in seen:
            seen.add(c.run.run_id)
            t["new_trials"] += c.run.trials
    out: dict[str, Any] = {"tables": per_table, "runs": len(seen),
                           "trials": sum(t["new_trials"] for t in per_table.values())}
    if s_per_trial is not None:
        if not s_per_trial > 0 or workers < 1:
            raise ConfigError(f"plan: need s_per_trial > 0 and workers >= 1, got {s_per_trial}, {workers}")
        out["estimate"] = {"s_per_trial": s_per_trial, "workers": workers,
                           "wall_h": round(out["trials"] * s_per_trial / workers / 3600, 2)}
    return out


def run_suite(table: str, cfg: SuiteConfig, backend: SkillBackend, workers: int = 1, out=None,
              skip_unavailable: bool = False, progress: bool = False, ray: str | None = None) -> dict[str, Any]:
    """Run ``table`` (or ``all``) and return the suite result (JSON-ready): the configuration, every cell's
    summary, each run's raw trials, Table 4's force-prediction error and timing. ``ray``: run the trials
    as Ray tasks (:func:`.workers.run_jobs`)."""
    from .suite_tafo import (
        tafo_noise_mse,  # lazy: dexmove_app.evaluation.suite_tafo takes about 0.5 s to import; only this path needs it
    )

    cells = build_cells(table, cfg)
    result = run_cells(cells, backend, workers, out, skip_unavailable, progress, ray=ray)
    result["config"] = {"table": table, **cfg.to_dict()}
    result["tables"] = sorted({c.table for c in cells}, key=SUITE_TABLES.index)
    if "table4" in result["tables"]:
        objects = tuple(cfg.objects) if cfg.objects else TABLE4_OBJECTS
        result["tafonet_mse"] = tafo_noise_mse(cfg.tafonet, cfg.datasets, objects, NOISE_SIGMAS, seed=cfg.seed,
                                               max_windows=cfg.tafo_windows)
    result["plan"] = plan(table, cfg)
    return result

"""The evaluation suite (issue 10): the paper's Tables 1-4 and the robustness study of Sec. 5.3 as cells of
seeded trials, run together on one worker pool, resumable, aggregated with Wilson intervals.

A **cell** is one entry of a table (say Table 1, Fric. B, yaw change 30-60 deg, ``dexmove``); it holds a
:class:`RunSpec`: the method, the friction condition, the objects, the number of trials, how they are drawn
(a yaw-change or distance bin), sensor noise and the support surface. Cells with the same ``RunSpec`` (the
``dexmove`` cell of the book in Table 3 and the sigma = 0 cell of the book in Table 4, for instance) share
one run, so nothing is simulated twice. A run's trials are :func:`~.trials.split_trials`: the cell's
``trials`` shared out over its objects, drawn from ``(seed, object, index)`` and the bin alone, so every
method meets the same initial and target poses.

**Execution.** All trials of all runs go to one ``spawn`` process pool, or to Ray with ``ray`` (or run
in-process with one worker; :mod:`.workers`); each trial runs on a fresh rig through
:func:`~.runner.run_trial`, so the results do not depend on the number of workers or on Ray. With ``out`` every finished trial is appended to its run's JSONL file
(``out/runs/<run id>.jsonl``, :class:`~.results.ResultsFile`), and re-running resumes.

**Methods that cannot run** (unknown name, missing checkpoint) are found before any trial by making
their skill once; they are an error listing each reason, or with ``skip_unavailable`` their cells are
reported as unavailable with the reason.

The table layouts live in :mod:`.suite_tables`, the report in :mod:`.suite_report`.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
import zlib
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

from hardware.errors import ConfigError, DexMoveError, check_choice
from hardware.rig import PERCEPTIONS, Perception
from hardware.scene import Scene
from hardware.scene.loader import FRICTION_SCENES
from hardware.scene.variants import ShimConfig, uneven_scene
from hardware.sim import TRACKER_MODELS, TrackerModel
from skills.move_goal import SuccessRule

from ..rig import load_scene_arg
from .backend import SkillBackend
from .methods import get_method
from .results import ResultsFile
from .runner import EvalConfig, run_trial
from .stats import summarize
from .trials import TrialConfig, TrialSpec, split_trials
from .workers import run_jobs

__all__ = ["Cell", "RunSpec", "SuiteConfig", "run_cells", "SUITE_TABLES"]

SUITE_TABLES = ("table1", "table2", "table3", "table4", "robustness")
Surface = Literal["flat", "uneven"]
SHIM_STREAM = 1007
"""Extra seed word of the shim stream: shims of trial i of object o are ``default_rng([seed, crc32(o), i, 1007])``."""


@dataclass(frozen=True)
class SuiteConfig:
    """What the suite runs. ``methods`` / ``objects`` override every table's own lists (None: the tables')."""

    trials: int = 30
    """Trials per cell (the paper: 30), shared out over the cell's objects."""
    seed: int = 0
    methods: tuple[str, ...] | None = None
    objects: tuple[str, ...] | None = None
    success_rule: SuccessRule = "paper"
    timeout_s: float | None = None
    """Overrides every method's time-out (s); None: each skill's own."""
    shims: ShimConfig = field(default_factory=ShimConfig)
    tafonet: str | None = None
    """TaFo-Net checkpoint directory for Table 4's force-prediction error; None: the error is unavailable."""
    datasets: tuple[str, ...] = ()
    """Episode stores whose held-out (validation) windows Table 4's error is computed on."""
    tafo_windows: int = 512
    """At most this many held-out windows per object for Table 4's error."""
    perception: Perception = "camera"
    """How every table's runs perceive the objects (the robustness study adds the other one beside it)."""

    def __post_init__(self) -> None:
        if self.trials < 1:
            raise ConfigError(f"SuiteConfig.trials must be >= 1, got {self.trials}")
        check_choice(self.perception, PERCEPTIONS, "SuiteConfig.perception")
        if self.timeout_s is not None and not self.timeout_s > 0:
            raise ConfigError(f"SuiteConfig.timeout_s must be > 0, got {self.timeout_s}")

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["methods"] = list(self.methods) if self.methods else None
        d["objects"] = list(self.objects) if self.objects else None
        d["datasets"] = list(self.datasets)
        return d


@dataclass(frozen=True)
class RunSpec:
    """One evaluation condition: what a run's trials are and how they are executed."""

    method: str
    objects: tuple[str, ...]
    trials: int
    seed: int = 0
    friction: Literal["A", "B"] = "A"
    trial: TrialConfig = field(default_factory=TrialConfig)
    tactile_noise_std: float = 0.0
    tracker_position_noise_m: float = 0.0
    tracker_yaw_noise_rad: float = 0.0
    tracker_dropout_prob: float = 0.0
    surface: Surface = "flat"
    shims: ShimConfig | None = None
    success_rule: SuccessRule = "paper"
    timeout_s: float | None = None
    rotate: int = 0
    """Which objects get the left-over trials when ``trials`` is not a multiple of the objects
    (:func:`~.trials.split_trials`)."""
    perception: Perception = "camera"
    tracker: TrackerModel | None = None
    """How the object tracker measures (:data:`hardware.sim.TrackerModel`); None: ArUco markers (the
    realistic sensors' tracker)."""

    def __post_init__(self) -> None:
        if self.tracker is not None:
            check_choice(self.tracker, TRACKER_MODELS, "RunSpec.tracker")
        if self.surface not in ("flat", "uneven"):
            raise ConfigError(f"RunSpec.surface must be 'flat' or 'uneven', got {self.surface!r}")
        check_choice(self.friction, sorted(FRICTION_SCENES), "RunSpec.friction")

    def identity(self) -> dict[str, Any]:
        """JSON-ready description; with the method's definition, what a results file must match."""
        d = json.loads(json.dumps(asdict(self)))
        d["shims"] = d["shims"] if self.surface == "uneven" else None
        if d["perception"] == "model":  # runs made before camera perception became the default resume
            del d["perception"]
        d["tracker"] = self.eval_config().tracker_run
        if d["tracker"] == "exact":  # runs made before the tracker models resume
            del d["tracker"]
        d["method_spec"] = get_method(self.method).to_dict()
        return d

    @property
    def run_id(self) -> str:
        text = json.dumps(self.identity(), sort_keys=True)
        safe = "".join(ch if ch.isalnum() else "_" for ch in self.method)
        return f"{safe}-{hashlib.sha1(text.encode()).hexdigest()[:12]}"

    def eval_config(self) -> EvalConfig:
        """The runner's configuration; an uneven surface keeps the shims (``clutter``) in the trial scene."""
        return EvalConfig(
            method=self.method, friction=self.friction, trials=self.trials, seed=self.seed, objects=self.objects,
            trial=replace(self.trial, clutter=self.surface == "uneven"), success_rule=self.success_rule,
            method_options={} if self.timeout_s is None else {"timeout_s": self.timeout_s},
            tactile_noise_std=self.tactile_noise_std, tracker_position_noise_m=self.tracker_position_noise_m,
            tracker_yaw_noise_rad=self.tracker_yaw_noise_rad, tracker_dropout_prob=self.tracker_dropout_prob,
            perception=self.perception, tracker=self.tracker)

    def make_trials(self, scene: Scene) -> list[TrialSpec]:
        """The run's trials, drawn on the bare table (shims never change the trials)."""
        return split_trials(scene, list(self.objects), self.trials, self.seed, replace(self.trial, clutter=False),
                            rotate=self.rotate)


@dataclass(frozen=True)
class Cell:
    """One entry of a table: ``labels`` say where it goes (method, friction, bin, object, sigma...)."""

    table: str
    labels: tuple[tuple[str, Any], ...]
    run: RunSpec

    @property
    def label_dict(self) -> dict[str, Any]:
        return dict(self.labels)


_SCENES: dict[str, Scene] = {}


def _scene(friction: str) -> Scene:
    if friction not in _SCENES:
        _SCENES[friction] = load_scene_arg(FRICTION_SCENES[friction])
    return _SCENES[friction]


def trial_world_scene(run: RunSpec, trial: TrialSpec) -> Scene:
    """The scene a trial is built from: the friction condition's scene, with shims under the object's
    start pose on an uneven surface (drawn from the trial's own stream)."""
    base = _scene(run.friction)
    if run.surface == "flat":
        return base
    rng = np.random.default_rng([int(trial.seed), zlib.crc32(trial.object.encode()), int(trial.index), SHIM_STREAM])
    return uneven_scene(base, trial.object, trial.start, rng, run.shims)


def _work(job: tuple[str, RunSpec, TrialSpec, SkillBackend]) -> tuple[str, dict[str, Any]]:
    run_id, run, trial, backend = job
    return run_id, run_trial(trial, run.eval_config(), backend, trial_world_scene(run, trial))


def check_methods(methods: list[str], backend: SkillBackend, timeout_s: float | None = None) -> dict[str, str]:
    """``{method: reason}`` for the methods that cannot run: unknown, or their skill cannot be made."""
    bad: dict[str, str] = {}
    for m in dict.fromkeys(methods):
        try:
            spec = get_method(m)
            opts = {**spec.options, **({} if timeout_s is None else {"timeout_s": timeout_s})}
            backend.make_skill(spec, opts)
        except DexMoveError as e:
            bad[m] = str(e).strip("'\"")
    return bad


def run_cells(cells: list[Cell], backend: SkillBackend, workers: int = 1, out: str | Path | None = None,
              skip_unavailable: bool = False, progress: bool = False,
              on_trial: Callable[[dict[str, Any]], None] | None = None, ray: str | None = None) -> dict[str, Any]:
    """Run every distinct :class:`RunSpec` of ``cells``; ``{"cells": [...], "runs": {...}, "unavailable",
    "timing"}`` with each cell's summary (:func:`~.stats.summarize`) and each run's trial records.
    ``workers`` processes, or Ray tasks with ``ray`` (:func:`.workers.run_jobs`)."""
    if workers < 1:
        raise ConfigError(f"workers must be >= 1, got {workers}")
    t0 = time.perf_counter()
    unavailable = check_methods([c.run.method for c in cells], backend, cells[0].run.timeout_s if cells else None)
    if unavailable and not skip_unavailable:
        by_reason: dict[str, list[str]] = {}
        for m, why in unavailable.items():
            by_reason.setdefault(why, []).append(m)
        listing = "; ".join(f"{', '.join(ms)}: {why}" for why, ms in by_reason.items())
        raise ConfigError(f"evaluation suite: {len(unavailable)} method(s) cannot run ({listing}). Choose others "
                          f"with --methods, or pass --skip-unavailable to report their cells as unavailable")
    runs: dict[str, RunSpec] = {}
    for c in cells:
        if c.run.method not in unavailable:
            runs.setdefault(c.run.run_id, c.run)
    trials = {rid: r.make_trials(_scene(r.friction)) for rid, r in runs.items()}
    stores = {rid: ResultsFile.open(Path(out) / "runs" / f"{rid}.jsonl", r.identity()) for rid, r in runs.items()} \
        if out is not None else {}
    done: dict[str, dict[str, dict[str, Any]]] = {rid: dict(stores[rid].done) if stores else {} for rid in runs}
    jobs = [(rid, runs[rid], t, backend) for rid in runs for t in trials[rid] if t.key not in done[rid]]
    resumed = sum(len(v) for v in done.values())

    def finished(rid: str, rec: dict[str, Any]) -> None:
        done[rid][rec["key"]] = rec
        if stores:
            stores[rid].append(rec)
        if on_trial:
            on_trial(rec)

    with _Bar(progress, len(jobs) + resumed, resumed) as advance:
        for rid, rec in run_jobs(_work, jobs, workers, ray):
            finished(rid, rec)
            advance()
    records = {rid: [done[rid][t.key] for t in trials[rid]] for rid in runs}
    out_cells = []
    for c in cells:
        entry: dict[str, Any] = {"table": c.table, **c.label_dict, "method": c.run.method}
        if c.run.method in unavailable:
            entry.update(unavailable=unavailable[c.run.method], n=0)
        else:
            rid = c.run.run_id
            summary = summarize(records[rid])
            entry.update(run_id=rid, **{k: v for k, v in summary.items() if k != "per_object"},
                         per_object=summary["per_object"])
        out_cells.append(entry)
    wall = time.perf_counter() - t0
    trial_walls = [r["wall_s"] for rid in runs for r in records[rid]]
    return {
        "cells": out_cells,
        "runs": {rid: {"spec": runs[rid].identity(), "trials": records[rid]} for rid in runs},
        "unavailable": unavailable,
        "timing": {"wall_s": round(wall, 2), "workers": workers, "ray": ray, "trials": sum(len(v) for v in records.values()),
                   "trials_run_now": len(jobs), "resumed_trials": resumed,
                   "mean_trial_wall_s": round(float(np.mean(trial_walls)), 3) if trial_walls else None,
                   "mean_trial_sim_s": _mean([r["sim_time_s"] for rid in runs for r in records[rid]])},
    }


def _mean(values: list[float]) -> float | None:
    vals = [v for v in values if v is not None and math.isfinite(v)]
    return round(float(np.mean(vals)), 3) if vals else None


class _Bar:
    """A rich progress bar on stderr over all trials of the suite (or nothing)."""

    def __init__(self, enabled: bool, total: int, completed: int):
        self.enabled, self.total, self.completed = enabled, total, completed

    def __enter__(self) -> Callable[[], None]:
        if not self.enabled:
            return lambda: None

        self._bar = Progress(TextColumn("[bold]eval suite"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                             console=Console(stderr=True))
        self._bar.__enter__()
        task = self._bar.add_task("suite", total=self.total, completed=self.completed)
        return lambda: self._bar.update(task, advance=1)

    def __exit__(self, *exc: object) -> None:
        if self.enabled:
            self._bar.__exit__(*exc)

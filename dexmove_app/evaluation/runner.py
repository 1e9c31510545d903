"""Run an evaluation: every trial on a fresh simulated rig, the skill of a method, success by the paper's rule.

``run_eval(EvalConfig(method="single_contact_push", friction="B", trials=3), backend)`` draws the trials
(:mod:`.trials`), runs each on its own rig built by :func:`dexmove_app.rig.build_sim_rig` - friction
A is the builtin ``default`` scene, B the builtin ``fric_b`` scene (tape strips) - and aggregates
(:mod:`.stats`)::

    {"success_rate", "success_ci95", "mean_time_s", "per_object": {name: {"success_rate", "mean_time_s", ...}},
     "trials": [...], ...}

**Success** is judged here, not by the skill: the object's true final pose (the simulator's, after the
skill returns) against the target with the paper's rule (Sec. 5.1; ``success_rule="corn"`` for CORN's
thresholds), and a self-collision of the hand at any control step fails the trial. ``time_s`` is the
skill's ``time_s`` metric (first contact to the end, as in the paper), else its duration.

**The skill** of a method comes from a :class:`~.backend.SkillBackend` (default: the registered skills,
:class:`~.backend.SkillsBackend`; tests pass one with scripted planners).

**Workers.** With ``workers > 1`` the trials run in a ``spawn`` process pool; each trial depends only
on its spec (a fresh rig seeded by the trial), so the results are the same for any number of workers
(``wall_s`` aside). **Resume.** With ``out``, each finished trial is appended to a JSONL file
(:mod:`.results`); re-running with the same file skips the finished ones.

**Recordings.** With a :class:`TrialRecording`, each trial is filmed (``<video_dir>/<object>-<index>.mp4``)
and/or logged for rerun (one ``.rrd`` per trial in ``rerun_parts``, merged by :func:`merge_rerun_parts` into
one recording with a subtree ``trials/<object>-<index>`` per trial); with ``only_failures`` the files of
the trials that succeeded are removed. Recordings render the world itself: they change no result.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

from hardware.errors import ConfigError, check_choice
from hardware.interfaces.arm import ArmKind
from hardware.rig import PERCEPTIONS, SENSOR_MODELS, Perception
from hardware.scene import CylinderObject, Scene
from hardware.scene.loader import FRICTION_SCENES, Friction
from hardware.sim import SensorModel, SimRigSettings, TrackerModel, build_sim_rig, tracker_model_for
from hardware.sim.arm_servo import ArmWatch
from skills.move_goal import MoveGoal, SuccessRule, is_success

from ..rig import load_scene_arg
from ..viz import make_watch
from .backend import SkillBackend, SkillsBackend
from .methods import get_method
from .results import ResultsFile
from .stats import summarize
from .trials import TrialConfig, TrialSpec, generate_trials, trial_scene
from .workers import WORKER_TRIALS, run_jobs

__all__ = ["FRICTION_SCENES", "WORKER_TRIALS", "EvalConfig", "TrialRecording", "merge_rerun_parts", "run_eval", "run_trial"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class TrialRecording:
    """What to record of each trial (see the module docstring); paths as strings so workers can take it."""

    video_dir: str | None = None
    rerun_parts: str | None = None
    """Folder of the per-trial ``.rrd`` files (merged at the end of :func:`run_eval`)."""
    only_failures: bool = False

    def video(self, trial: TrialSpec) -> Path | None:
        return None if self.video_dir is None else Path(self.video_dir) / f"{trial_file_stem(trial)}.mp4"

    def rerun(self, trial: TrialSpec) -> Path | None:
        return None if self.rerun_parts is None else Path(self.rerun_parts) / f"{trial_file_stem(trial)}.rrd"


def trial_file_stem(trial: TrialSpec) -> str:
    """``large_can-3`` for the trial ``large can/3``: a file name for its recordings."""
    return f"{trial.object.replace(' ', '_').replace('/', '_')}-{trial.index}"


def merge_rerun_parts(parts: Path, out: Path, stems: list[str]) -> Path | None:
    """The per-trial recordings ``parts/<stem>.rrd`` that exist, as one recording ``out`` (the parts are
    removed); None when there is none (every trial succeeded, with ``only_failures``)."""
    import rerun as rr  # lazy: rerun-sdk is optional (the viz extra), needed only with --rerun

    files = [parts / f"{k}.rrd" for k in stems if (parts / f"{k}.rrd").exists()]
    if not files:
        logger.warning("rerun: no trial recorded into %s (only failures are kept, and none failed)", out)
        return None
    streams = [rr.chunk.RrdReader(f).stream() for f in files]
    merged = streams[0] if len(streams) == 1 else rr.chunk.LazyChunkStream.merge(*streams)
    merged.write_rrd(out, application_id="dexmove", recording_id=f"dexmove-eval-{out.stem}")
    for f in files:
        f.unlink()
    return out



@dataclass(frozen=True)
class EvalConfig:
    """One evaluation: a method on a scene (or a friction condition), ``trials`` per object."""

    method: str = "single_contact_push"
    friction: Friction = "A"
    scene: str | None = None
    """A builtin scene name or a YAML path; None: the builtin scene of ``friction``."""
    trials: int = 3
    seed: int = 0
    objects: tuple[str, ...] | None = None
    """Objects to evaluate (names or aliases); None: every object of the scene."""
    trial: TrialConfig = field(default_factory=TrialConfig)
    success_rule: SuccessRule = "paper"
    yaw_symmetric_cylinders: bool = False
    """False (the paper's benchmark: cans carry markers and their yaw counts); True: a cylinder's goal has a
    free yaw (only its position counts)."""
    method_options: dict[str, Any] = field(default_factory=dict)
    """Extra skill options on top of the method's own (e.g. ``{"timeout_s": 30}``)."""
    tracker_position_noise_m: float = 0.0
    tracker_yaw_noise_rad: float = 0.0
    tracker_dropout_prob: float = 0.0
    tactile_noise_std: float = 0.0
    arm: ArmKind = "floating"
    """``floating`` wrist or the ``fr3`` arm (its reachability clamps, link contacts and joint speeds are
    then measured per trial)."""
    perception: Perception = "camera"
    """The skill's object clouds from the three depth cameras (as on the robot) or, privileged, from the
    scene ``model`` (:data:`hardware.rig.Perception`)."""
    sensors: SensorModel = "realistic"
    """The depth cameras' errors (:data:`hardware.rig.SensorModel`; no cameras run under ``model`` perception)
    and, unless ``tracker`` is given, the object tracker's."""
    tracker: TrackerModel | None = None
    """How the object tracker measures (:data:`hardware.sim.TrackerModel`); None: as the sensors (ArUco
    markers seen by the cameras with realistic sensors, the exact state with ideal ones)."""

    def __post_init__(self) -> None:
        check_choice(self.friction, sorted(FRICTION_SCENES), "friction")
        if self.trials < 1:
            raise ConfigError(f"trials must be >= 1, got {self.trials}")
        check_choice(self.perception, PERCEPTIONS, "perception")
        check_choice(self.sensors, SENSOR_MODELS, "sensors")
        tracker_model_for(self.sensors, self.tracker)  # checks the choice
        if self.success_rule not in ("paper", "corn"):
            raise ConfigError(f"success_rule must be 'paper' or 'corn', got {self.success_rule!r}")

    @property
    def sensors_run(self) -> SensorModel | None:
        """The camera errors the trials ran with; None under ``model`` perception (no cameras)."""
        return self.sensors if self.perception == "camera" else None

    @property
    def tracker_run(self) -> TrackerModel:
        """The tracker model the trials ran with (:func:`hardware.sim.tracker_model_for`)."""
        return tracker_model_for(self.sensors, self.tracker)

    @property
    def scene_arg(self) -> str:
        return self.scene if self.scene is not None else FRICTION_SCENES[self.friction]

    def identity(self) -> dict[str, Any]:
        """What a results file must match to be resumed (JSON-ready). Options added later are left out at
        their defaults, so files written before them still resume."""
        d = asdict(self)
        d["scene"] = self.scene_arg
        d["objects"] = list(self.objects) if self.objects else None
        if d["arm"] == "floating":
            del d["arm"]
        d["tracker"] = self.tracker_run
        if d["tracker"] == "exact":  # files written before the tracker models
            del d["tracker"]
        if d["perception"] == "model":  # files written before camera perception became the default; no cameras
            del d["perception"], d["sensors"]
        if d["trial"]["reach_m"] is None:
            del d["trial"]["reach_m"]
        return d




def trial_goal(trial: TrialSpec, scene: Scene, cfg: EvalConfig) -> MoveGoal:
    """The goal of ``trial``: its target, with a free yaw for cylinders under ``yaw_symmetric_cylinders``."""
    free = cfg.yaw_symmetric_cylinders and isinstance(scene.object(trial.object), CylinderObject)
    return MoveGoal.at(trial.object, trial.target, yaw_free=free)


def run_trial(trial: TrialSpec, cfg: EvalConfig, backend: SkillBackend | None = None,
              scene: Scene | None = None, recording: TrialRecording | None = None) -> dict[str, Any]:
    """Run one trial on a fresh simulated rig; the JSON-ready record of its outcome (with ``recording`` and
    a video kept of it: ``video``, its path)."""
    backend = backend or SkillsBackend()
    scene = scene or load_scene_arg(cfg.scene_arg)
    method = get_method(cfg.method)
    settings = SimRigSettings(seed=trial.sim_seed, perception=cfg.perception, sensors=cfg.sensors,
                              tracker=cfg.tracker_run,
                              tactile_noise_std=cfg.tactile_noise_std,
                              tracker_position_noise_m=cfg.tracker_position_noise_m,
                              tracker_yaw_noise_rad=cfg.tracker_yaw_noise_rad,
                              tracker_dropout_prob=cfg.tracker_dropout_prob, arm=cfg.arm)
    world, rig = build_sim_rig(settings, scene=trial_scene(scene, trial, cfg.trial.clutter))
    collided: list[str] = []
    steps = [0]
    arm_watch = ArmWatch(world)

    def watch(event: Any) -> None:
        if event.kind == "step":
            steps[0] += 1
            arm_watch.observe()
            if not collided:
                hits = world.self_collisions(min_penetration_m=5e-4)
                collided.extend(f"{a}/{b}" for a, b, _ in hits)

    goal = trial_goal(trial, scene, cfg)
    rec = recording or TrialRecording()
    stem = trial_file_stem(trial)
    observed = make_watch(world, world.scene, rec.video(trial), None, rec.rerun(trial), prefix=f"trials/{stem}",
                          recording_name=f"trial {trial.key}")

    def events(event: Any) -> None:
        watch(event)
        observed.skill_event(event)

    wall0 = time.perf_counter()
    with rig, observed.attached(rig):
        skill = backend.make_skill(method, {**method.options, **cfg.method_options})
        try:
            res = skill.run(rig, goal, events=events)
            status, message, metrics, duration = res.status, res.message, dict(res.metrics), res.duration_s
        except ConfigError as e:  # the method refused the goal before moving
            status, message, metrics, duration = "rejected", str(e), {}, 0.0
        final = world.object_pose(trial.object).to_pose2d()
    self_collision = bool(collided) or bool(metrics.get("self_collision"))
    success = is_success(trial.start, goal, final, self_collision, cfg.success_rule)
    pos_err = final.distance_to(trial.target)
    yaw_err = abs(final.yaw_error_to(trial.target))
    time_s = metrics.get("time_s")
    if time_s is None or not math.isfinite(float(time_s)):
        time_s = duration if status != "rejected" else None
    files = {k: p for k, p in (("video", rec.video(trial)), ("rerun", rec.rerun(trial))) if p is not None}
    if success and rec.only_failures:
        for p in files.values():
            p.unlink(missing_ok=True)
        files = {}
    logger.info("trial %s: %s (%s) %.1f cm %.1f deg", trial.key, "ok" if success else "failed", status,
                100 * pos_err, math.degrees(yaw_err))
    record = {
        "key": trial.key, **trial.to_dict(), "method": cfg.method, "success": success, "status": status,
        "skill_success": status == "succeeded", "message": message,
        "final": [round(v, 6) for v in final.as_array().tolist()], "pos_err_m": round(pos_err, 5),
        "yaw_err_deg": round(math.degrees(yaw_err), 3), "time_s": None if time_s is None else round(float(time_s), 4),
        "self_collision": self_collision, "self_collision_pairs": collided[:4], "sim_time_s": round(duration, 3),
        "control_steps": steps[0], "wall_s": round(time.perf_counter() - wall0, 3),
        "metrics": {k: v for k, v in metrics.items() if isinstance(v, bool | int | float | str) or v is None},
        "arm": cfg.arm, "perception": cfg.perception, "sensors": cfg.sensors_run, "tracker": cfg.tracker_run,
    }
    if world.arm_servo is not None:
        record.update(arm_watch.summary(), arm_reach_clamps=rig.arm.reach.clamps)
    if "video" in files:
        record["video"] = str(files["video"])
    return record


_WORKER_SCENE: dict[str, Scene] = {}


def _work(job: tuple[TrialSpec, EvalConfig, SkillBackend, TrialRecording | None]) -> dict[str, Any]:
    trial, cfg, backend, recording = job
    if cfg.scene_arg not in _WORKER_SCENE:
        _WORKER_SCENE[cfg.scene_arg] = load_scene_arg(cfg.scene_arg)
    return run_trial(trial, cfg, backend, _WORKER_SCENE[cfg.scene_arg], recording)


def run_eval(cfg: EvalConfig, backend: SkillBackend | None = None, workers: int = 1, out: str | Path | None = None,
             progress: bool = False, on_trial: Callable[[dict[str, Any]], None] | None = None,
             video_dir: Path | None = None, rerun: Path | None = None, only_failures: bool = False,
             ray: str | None = None) -> dict[str, Any]:
    """Run (or resume, with ``out``) the evaluation ``cfg``; the aggregated report (JSON-ready). ``workers``
    processes, or Ray tasks with ``ray`` ("auto", "host:port" or "local"; :func:`.workers.run_jobs`).

    ``video_dir``: a video per trial run now (resumed trials are not re-run, so not filmed); ``rerun``: one
    rerun recording of the trials run now; ``only_failures``: keep the recordings of failed trials only."""
    backend = backend or SkillsBackend()
    if workers < 1:
        raise ConfigError(f"workers must be >= 1, got {workers}")
    method = get_method(cfg.method)  # unknown methods fail before any work
    scene = load_scene_arg(cfg.scene_arg)
    trials = generate_trials(scene, list(cfg.objects) if cfg.objects else None, cfg.trials, cfg.seed, cfg.trial)
    store = ResultsFile.open(out, cfg.identity()) if out is not None else None
    done: dict[str, dict[str, Any]] = dict(store.done) if store else {}
    todo = [t for t in trials if t.key not in done]
    logger.info("%d trials (%d per object, %d objects), %d to run, %d workers", len(trials), cfg.trials,
                len({t.object for t in trials}), len(todo), workers)
    parts = None if rerun is None else Path(rerun).with_name(Path(rerun).stem + ".parts")
    recording = None
    if video_dir is not None or rerun is not None:
        recording = TrialRecording(None if video_dir is None else str(video_dir), None if parts is None else str(parts),
                                   only_failures)

    def finished(rec: dict[str, Any]) -> None:
        done[rec["key"]] = rec
        if store:
            store.append(rec)
        if on_trial:
            on_trial(rec)

    bar = _progress(progress, len(trials), len(trials) - len(todo), cfg)
    here = ray is None and (workers == 1 or len(todo) <= 1)  # in this process, with the scene loaded above
    results = (run_trial(t, cfg, backend, scene, recording) for t in todo) if here else \
        run_jobs(_work, [(t, cfg, backend, recording) for t in todo], workers, ray)
    with bar as advance:
        for rec in results:
            finished(rec)
            advance(rec)
    records = [done[t.key] for t in trials]
    merged = None
    if parts is not None and todo:
        merged = merge_rerun_parts(parts, Path(rerun), [trial_file_stem(t) for t in todo])
        if parts.exists() and not any(parts.iterdir()):
            parts.rmdir()
    report: dict[str, Any] = {
        "method": cfg.method, "skill": method.skill, "scene": scene.name, "friction": cfg.friction if cfg.scene is None
        else None, "seed": cfg.seed, "trials_per_object": cfg.trials, "success_rule": cfg.success_rule,
        "clutter": cfg.trial.clutter, "arm": cfg.arm, "perception": cfg.perception,
        "sensors": cfg.sensors_run, "tracker": cfg.tracker_run, "resumed_trials": len(trials) - len(todo),
    }
    report.update(summarize(records))
    if recording is not None:
        report["recordings"] = {"videos": [r["video"] for r in records if "video" in r],
                                "rerun": None if merged is None else str(merged)}
    report["trials"] = records
    return report


class _progress:
    """A rich progress bar on stderr (or nothing); ``with _progress(...) as advance: advance(record)``."""

    def __init__(self, enabled: bool, total: int, completed: int, cfg: EvalConfig):
        self.enabled, self.total, self.completed, self.cfg = enabled, total, completed, cfg
        self.ok = 0

    def __enter__(self) -> Callable[[dict[str, Any]], None]:
        if not self.enabled:
            return lambda rec: None

        self._bar = Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                             TextColumn("{task.fields[status]}"), TimeRemainingColumn(),
                             console=Console(stderr=True))
        self._bar.__enter__()
        self._task = self._bar.add_task(f"eval {self.cfg.method} ({self.cfg.scene_arg})", total=self.total,
                                        completed=self.completed, status="")

        def advance(rec: dict[str, Any]) -> None:
            self.ok += bool(rec["success"])
            self._bar.update(self._task, advance=1, status=f"{rec['key']}: {'ok' if rec['success'] else 'fail'} "
                             f"({self.ok} ok)")

        return advance

    def __exit__(self, *exc: object) -> None:
        if self.enabled:
            self._bar.__exit__(*exc)


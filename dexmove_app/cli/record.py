"""``dexmove record ...``: record demonstrations (tactile streams + object and target poses at 30 FPS)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import typer
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

from hardware.errors import ConfigError

from ._common import RAY_HELP, PerceptionOpt, console, err_console, log_command_start, print_json, run_cli

app = typer.Typer(help="Record demonstrations into a DexMove episode store.", no_args_is_help=True)


@app.command("demo")
@run_cli
def demo(
    out: Annotated[Path, typer.Option(help="Episode store directory (created; --resume continues it).")],
    sim: Annotated[bool, typer.Option("--sim", help="Scripted expert pushes in the MuJoCo world (sim_demo).")] = False,
    hardware: Annotated[Path | None, typer.Option(help="Hardware rig config: record the wearable device "
                                                       "(human_demo) with its tactile sensor and tracker.")] = None,
    scene: Annotated[str | None, typer.Option(help="--sim: builtin scene name or YAML path.")] = None,
    episodes: Annotated[int, typer.Option(help="--sim: work units (pushes) to run.")] = 100,
    seed: Annotated[int, typer.Option(help="--sim: seed of the push parameters.")] = 0,
    objects: Annotated[str | None, typer.Option(help="--sim: comma-separated objects to push (default all).")] = None,
    tactile_noise: Annotated[float, typer.Option(help="--sim: std of the simulated tactile noise.")] = 0.0,
    resume: Annotated[bool, typer.Option(help="Continue an existing store made with the same settings.")] = False,
    object_name: Annotated[str | None, typer.Option("--object", help="--hardware: the pushed object.")] = None,
    target: Annotated[str | None, typer.Option(help="--hardware: target pose 'x,y,yaw_deg' (m, m, deg).")] = None,
    seconds: Annotated[float, typer.Option(help="--hardware: recording length (s).")] = 20.0,
    json_out: Annotated[bool, typer.Option("--json", help="Print the summary as JSON.")] = False,
) -> None:
    """Record demonstrations: simulated (--sim) or with the wearable tactile device (--hardware RIG.yaml).

    Examples:
      dexmove record demo --sim --episodes 200 --out data/demos_v1
      dexmove record demo --sim --episodes 300 --out data/demos_v1 --resume
      dexmove record demo --hardware rig.yaml --object book --target 0.2,0.1,30 --seconds 15 --out data/human
    """
    if sim == (hardware is not None):
        raise ConfigError("record demo: give exactly one of --sim or --hardware RIG.yaml")
    log_command_start(seed=seed, config={"out": str(out), "sim": sim, "hardware": hardware, "scene": scene,
                                         "episodes": episodes, "objects": objects, "tactile_noise": tactile_noise,
                                         "object": object_name, "target": target, "seconds": seconds,
                                         "resume": resume})
    if sim:
        _sim(out, scene, episodes, seed, objects, tactile_noise, resume, json_out)
    else:
        _hardware(out, hardware, object_name, target, seconds, resume, json_out)


def _sim(out, scene, episodes, seed, objects, tactile_noise, resume, json_out) -> None:

    from dexmove.recording import (  # lazy: only this command needs it (`dexmove --help` stays fast)
        SimDemoConfig,
        record_sim_demos,
    )

    from ..rig import load_scene_arg  # lazy: only this command needs it (`dexmove --help` stays fast)

    cfg = SimDemoConfig(episodes=episodes, seed=seed, tactile_noise_std=tactile_noise,
                        objects=tuple(o.strip() for o in objects.split(",")) if objects else None)
    with Progress(TextColumn("recording"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                  TextColumn("{task.fields[last]}"), console=err_console, transient=json_out) as bar:
        task = bar.add_task("demos", total=episodes, last="")

        def on_unit(unit: int, stats: dict) -> None:
            verdict = "ok" if stats["accepted"] else f"rejected ({stats.get('reason')})"
            bar.update(task, advance=1, last=f"unit {unit}: {stats['object']} {verdict}")

        summary = record_sim_demos(out, load_scene_arg(scene), cfg, resume=resume, on_unit=on_unit)
    if json_out:
        print_json(summary)
    else:
        console.print(f"{summary.out}: {summary.episodes} episodes, {summary.frames} frames "
                      f"(+{summary.accepted_now} accepted, {summary.rejected_now} rejected, "
                      f"{summary.skipped_done} already done) in {summary.wall_s:.1f} s")


def _parse_target(text: str | None):
    from hardware.geometry import Pose2D  # lazy: only this command needs it (`dexmove --help` stays fast)

    if text is None:
        raise ConfigError("record demo --hardware: --target 'x,y,yaw_deg' is required")
    try:
        x, y, yaw = (float(v) for v in text.split(","))
    except ValueError:
        raise ConfigError(f"record demo: --target must be 'x,y,yaw_deg' (three numbers), got {text!r}") from None
    return Pose2D.from_degrees(x, y, yaw)


def _hardware(out, rig_config, object_name, target, seconds, resume, json_out) -> None:
    from dexmove.data import EpisodeStore  # lazy: only this command needs it (`dexmove --help` stays fast)
    from dexmove.recording.human_demo import (
        record_human_demo,  # lazy: only this command needs it (`dexmove --help` stays fast)
    )
    from hardware.drivers import (  # lazy: only this command needs it (`dexmove --help` stays fast)
        build_hardware_rig,
        load_hardware_config,
    )

    goal = _parse_target(target)
    if object_name is None:
        raise ConfigError("record demo --hardware: --object NAME is required")
    rig = build_hardware_rig(load_hardware_config(rig_config))
    store = EpisodeStore.create(out, {"producer": "dexmove record demo --hardware", "version": 1},
                                flush_every=1, exist_ok=resume)
    with store, rig.tactile, rig.tracker:  # flushed on every way out, Ctrl-C included
        err_console.print(f"recording {seconds:.0f} s: keep the fingertips off the object for the first moment")
        index = record_human_demo(store, rig.tactile, rig.tracker, rig.clock, object_name, goal, seconds)
    info = {"out": str(out), "episode": index, "frames": store.meta(index)["num_frames"]}
    if json_out:
        print_json(info)
    else:
        console.print(f"stored episode {index} ({info['frames']} frames) in {out}")


@app.command("rollouts")
@run_cli
def rollouts(
    out: Annotated[Path, typer.Option(help="Episode store directory (created; --resume continues it).")],
    trials: Annotated[int, typer.Option(help="Trials per object of the scene (the total, this times the number of "
                                             "objects, is printed before starting).")] = 50,
    method: Annotated[str, typer.Option(help="Evaluation method that drives the skill (`dexmove eval methods`).")] = "replan",
    scene: Annotated[str, typer.Option(help="Builtin scene name or YAML path.")] = "default",
    seed: Annotated[int, typer.Option(help="Trial seed (the benchmark `dexmove eval` uses 0).")] = 1,
    keep: Annotated[Literal["success", "all"], typer.Option(help="Push segments to store: 'success' or 'all'.")] = "success",
    max_recoveries: Annotated[int, typer.Option(help="Recoveries (re-contacts) per trial.")] = 5,
    expert_share: Annotated[float, typer.Option(help="--method dagger: share of chunks the expert executes "
                                                     "(DAgger's beta; 0: the learned policy drives).")] = 0.0,
    workers: Annotated[int, typer.Option(help="Worker processes (with --ray local: the cluster's CPUs).")] = 1,
    ray: Annotated[str | None, typer.Option("--ray", help=RAY_HELP)] = None,
    resume: Annotated[bool, typer.Option(help="Continue an existing store made with the same settings.")] = False,
    json_out: Annotated[bool, typer.Option("--json", help="Print the summary as JSON.")] = False,
    perception: PerceptionOpt = "camera",
) -> None:
    """Closed-loop rollouts of a planner in the simulator, stored as 'rollout' episodes (one per push
    segment) that `dexmove train policy` reads beside synthesis episodes. With `--method dagger` the
    learned DexMove-Policy drives and the replan expert labels every planned chunk ('relabel' episodes:
    DAgger; store every segment with `--keep all`).

    Examples:
      dexmove record rollouts --out /work/datasets/rollouts_v1 --trials 150 --workers 2
      dexmove record rollouts --out /work/datasets/rollouts_v1 --trials 150 --workers 2 --resume
      dexmove record rollouts --out /work/datasets/dagger_v1 --method dagger --keep all --seed 3 --workers 2
      dexmove record rollouts --out /work/datasets/rollouts_v2 --trials 150 --ray auto
    """

    from ..evaluation import SkillsBackend  # lazy: only this command needs it (`dexmove --help` stays fast)
    from ..evaluation.rollouts import (  # lazy: only this command needs it (`dexmove --help` stays fast)
        RolloutConfig,
        record_rollouts,
    )
    from ..rig import load_scene_arg  # lazy: only this command needs it (`dexmove --help` stays fast)

    options: dict = {"max_recoveries": max_recoveries}
    if expert_share:
        options["expert_share"] = expert_share
    cfg = RolloutConfig(method=method, scene=scene, trials_per_object=trials, seed=seed, keep=keep,
                        method_options=options, perception=perception)
    log_command_start(seed=seed, config={"out": str(out), "workers": workers, "resume": resume, "rollouts": cfg})
    n_objects = len(load_scene_arg(scene).objects)
    err_console.print(f"{trials} trials per object x {n_objects} objects = {trials * n_objects} trials ({method}, "
                      f"{workers} worker{'s' if workers != 1 else ''}, {perception} perception)")
    ok = [0, 0]
    with Progress(TextColumn("rollouts"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                  TextColumn("{task.fields[last]}"), console=err_console, transient=json_out) as bar:
        task = bar.add_task("rollouts", total=None, last="")

        def progress(stats: dict) -> None:
            ok[0] += 1
            ok[1] += int(stats["success"])
            bar.update(task, advance=1, last=f"{stats['trial']}: {'ok' if stats['success'] else 'fail'} "
                                             f"({ok[1]}/{ok[0]} succeeded)")

        summary = record_rollouts(out, cfg, SkillsBackend(), workers=workers, resume=resume, progress=progress,
                                  ray=ray)
    if json_out:
        print_json(summary)
    else:
        console.print(f"{out}: {summary['trials']} trials this run ({summary['succeeded']} succeeded), "
                      f"{summary['episodes']} episodes, {summary['frames']} frames; "
                      f"{summary['store_episodes']} episodes in the store")

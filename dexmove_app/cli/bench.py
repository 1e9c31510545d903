"""``dexmove bench ...``: throughput benchmarks (timing targets live here, never in tests)."""

from __future__ import annotations

from typing import Annotated

import typer
from rich.progress import Progress, TextColumn, TimeElapsedColumn

from hardware.errors import ConfigError

from ._common import PerceptionOpt, console, err_console, log_command_start, print_json, run_cli, working
from .run import ArmOpt

app = typer.Typer(help="Benchmarks: the simulator, synthesis, the networks' latency, the tactile pipeline, the "
                       "parser, the Allegro driver, evaluation, perception and tasks; each states its goal.",
                  no_args_is_help=True)


@app.command("sim")
@run_cli
def sim(
    scene: Annotated[str | None, typer.Argument(help="Builtin scene name or YAML path (default: builtin).")] = None,
    seconds: Annotated[float, typer.Option(help="Simulated seconds per measurement.")] = 5.0,
    camera_frames: Annotated[int, typer.Option(help="Frames per camera for the fps figure (0 skips cameras).")] = 5,
    json_out: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Physics steps/s and real-time factors, with and without tactile + tracking at 30 Hz, on the floating
    wrist and on the FR3; camera fps apart.

    Goals on a 2-core CPU: physics alone >= 20x real time; with sensors >= 3x; on the FR3 with sensors >= 10x.

    Examples:
      dexmove bench sim --json
      dexmove bench sim fric_b --seconds 10 --camera-frames 0
    """
    from ..benchmarks.sim import bench_sim  # lazy: only this command needs it (`dexmove --help` stays fast)
    from ..rig import load_scene_arg  # lazy: only this command needs it (`dexmove --help` stays fast)

    with working(f"timing the simulator ({seconds:g} simulated s per measurement)"):
        res = bench_sim(load_scene_arg(scene), seconds=seconds, camera_frames=camera_frames)
    if json_out:
        print_json(res)
        return
    console.print(f"scene {res['scene']}: timestep {res['timestep_ms']:.2f} ms, control {res['control_hz']:.0f} Hz")
    console.print(f"physics alone: {res['physics_steps_per_s']:.0f} steps/s = {res['realtime_factor']:.1f}x real time")
    console.print(f"with tactile + tracking at 30 Hz: {res['realtime_factor_with_sensors']:.1f}x real time")
    for k, v in res["camera_fps"].items():
        console.print(f"camera {k}: {v:.1f} fps (colour + depth + segmentation)")
    arm = res["arm"]
    console.print(f"on the FR3 ({arm['arm_dof']} joints, servo IK at 30 Hz): physics {arm['realtime_factor']:.1f}x, "
                  f"with tactile + tracking {arm['realtime_factor_with_sensors']:.1f}x real time")


@app.command("synth")
@run_cli
def synth(
    units: Annotated[int, typer.Option(help="Work units per measurement.")] = 12,
    workers: Annotated[int, typer.Option(help="Also measure this many local worker processes (1: skip).")] = 2,
    seed: Annotated[int, typer.Option(help="Seed of the units.")] = 0,
    json_out: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Trajectory-synthesis throughput: validated episodes per core-second, acceptance, seconds per stage.

    Goal on a 2-core CPU: >= 1 validated episode per core-second; 2 workers >= 1.7x one.

    Examples:
      dexmove bench synth --json
      dexmove bench synth --units 24 --workers 1
    """
    from dexmove.synthesis.bench import (
        bench_synth,  # lazy: only this command needs it (`dexmove --help` stays fast)
    )

    with working(f"synthesising {units} units on 1 and {workers} workers"):
        res = bench_synth(units=units, workers=workers, seed=seed)
    if json_out:
        print_json(res)
        return
    console.print(f"1 worker: {res['episodes_per_core_s']:.2f} episodes/core-s, replay acceptance "
                  f"{res['accept_rate']:.0%}, stage seconds {res['stage_seconds']}")
    if "multi" in res:
        m = res["multi"]
        console.print(f"{m['workers']} workers: {m['episodes_per_core_s']:.2f} episodes/core-s, speed-up {res['speedup']}x")


LATENCY_BUDGET_S = 30.0
"""Default wall-time budget of `dexmove bench latency` (s): it answers within a minute on a loaded 2-core CPU."""


@app.command("latency")
@run_cli
def latency(
    repeats: Annotated[int, typer.Option(help="Timed action chunks per config, at most (see --budget-s).")] = 200,
    threads: Annotated[int, typer.Option(help="torch CPU threads (1: the skill's setting on a shared 2-core machine).")] = 1,
    config: Annotated[list[str] | None, typer.Option("--config", help="What to time: 'shipped' (the shipped "
                                                                       "checkpoints) and/or presets (default: "
                                                                       "shipped, small and paper).")] = None,
    budget_s: Annotated[float, typer.Option(help="Wall seconds for all timings together (0: no limit); each "
                                                 "measurement stops at its share, after 3 samples.")] = LATENCY_BUDGET_S,
    json_out: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Latency of one action chunk (TaFo-Net + DexMove-Policy, 10-step sampler) and of the contact policy,
    batch 1, for the shipped checkpoints and beside them the small and paper presets, against a plain eager
    implementation of the same networks.

    Goal for the shipped networks on one thread of a 2-core CPU: chunk median <= 8 ms, p99 <= 12 ms (the
    top-level chunk_ms_median / chunk_ms_p99). Progress on stderr; the
    run keeps to --budget-s (30 s by default; tracing the paper config can add 15 s), so it answers within a minute on a loaded machine; the number
    of samples behind each figure is reported.

    Examples:
      dexmove bench latency --json
      dexmove bench latency --config small --repeats 500 --budget-s 0
    """
    from dexmove.nets.latency import (
        bench_latency,  # lazy: only this command needs it (`dexmove --help` stays fast)
    )

    if budget_s < 0:
        raise ConfigError(f"--budget-s must be >= 0 (0: no limit), got {budget_s}")
    presets = tuple(config or ("shipped", "small", "paper"))
    with Progress(TextColumn("[bold]latency[/]"), TextColumn("{task.description}"), TimeElapsedColumn(),
                  console=err_console, transient=True) as bar:
        job = bar.add_task("building the networks", total=None)
        res = bench_latency(presets, repeats=repeats, threads=threads, budget_s=budget_s or float("inf"),
                            progress=lambda name, what: bar.update(job, description=f"{name}: {what}"))
    if json_out:
        print_json(res)
        return
    for name, r in res["configs"].items():
        console.print(f"{name}: chunk median {r['chunk_ms_median']:.2f} ms, p99 {r['chunk_ms_p99']:.2f} ms "
                      f"(eager {r['eager_chunk_ms_median']:.2f} ms, {r['speedup_vs_eager']:.1f}x); "
                      f"TaFo-Net {r['tafonet_ms_median']:.2f} ms; contact {r['contact_ms_median']:.1f} ms "
                      f"[{r['samples']['chunk']} chunks timed]")
    if "shipped" in res["configs"]:
        r = res["configs"]["shipped"]
        ok = r["chunk_ms_median"] <= 8.0 and r["chunk_ms_p99"] <= 12.0
        console.print(f"{'[green]PASS[/]' if ok else '[red]FAIL[/]'} shipped networks: chunk median <= 8 ms and "
                      f"p99 <= 12 ms ({res['threads']} thread{'s' if res['threads'] != 1 else ''})")


@app.command("tactile")
@run_cli
def tactile(
    frames: Annotated[int, typer.Option(help="Synthetic presses with ground truth.")] = 60,
    seconds: Annotated[float, typer.Option(help="Timed seconds of the sparse-LK pipeline (Farneback: half).")] = 2.0,
    seed: Annotated[int, typer.Option(help="Renderer seed.")] = 0,
    calib_presses: Annotated[int, typer.Option(help="Rendered 2 mm sphere presses for the depth table.")] = 24,
    json_out: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Tactile image pipeline on synthetic 640x480 frames: frames/s on one thread, marker and depth errors,
    for the sparse Lucas-Kanade tracker and for Farneback flow; frames/s with the four fingers side by side.

    Goals on a 2-core CPU: >= 600 frames/s (sparse LK), marker error <= 0.2 px, depth error <= 0.05 mm RMS;
    four fingers side by side >= 960 frames/s (2x the 480 of four sensors at 120 fps).

    Examples:
      dexmove bench tactile --json
    """
    from dexmove.tactile.bench import (
        bench_tactile,  # lazy: only this command needs it (`dexmove --help` stays fast)
    )

    with working(f"rendering {frames} presses and timing the tactile pipeline for {seconds:g} s"):
        res = bench_tactile(num_frames=frames, seconds=seconds, seed=seed, calib_presses=calib_presses)
    if json_out:
        print_json(res)
        return
    console.print(f"sparse LK: {res['frames_per_s']:.0f} frames/s ({res['frames_per_cpu_s']:.0f} per CPU-s), marker "
                  f"error {res['marker_err_px']:.3f} px RMS, depth error {res['depth_err_mm']:.3f} mm RMS")
    console.print(f"four fingers side by side ({res['four_finger_parallel']}, the driver's default): "
                  f"{res['four_finger_frames_per_s']:.0f} frames/s; on {res['four_finger_threads']} threads "
                  f"{res['four_finger_threads_frames_per_s']:.0f}, on {res['four_finger_processes']} processes "
                  f"{res['four_finger_processes_frames_per_s']:.0f}, one after another "
                  f"{res['four_finger_serial_frames_per_s']:.0f} (four sensors at 120 fps need 480)")
    console.print(f"Farneback: {res['farneback_frames_per_s']:.0f} frames/s, marker error "
                  f"{res['farneback_marker_err_px']:.3f} px RMS (load average {res['load_avg_1min']})")


@app.command("parse")
@run_cli
def parse(
    commands: Annotated[str | None, typer.Option(help="Command set YAML (default: tasks/data/commands.yaml).")] = None,
    parser: Annotated[str, typer.Option(help="Goal parser backend: offline or llm.")] = "offline",
    model: Annotated[str | None, typer.Option(help="llm parser: local model folder or cached model name.")] = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Parse accuracy on the repository's command set: right objects and targets within 2 cm and 5 deg.

    Goal for the offline parser: >= 95 %.

    Examples:
      dexmove bench parse --json
      dexmove bench parse --parser llm --model ./models/qwen
    """
    from tasks.parse_bench import (  # lazy: only this command needs it (`dexmove --help` stays fast)
        COMMANDS_FILE,
        run_parse_bench,
    )

    options = {"model": model} if parser == "llm" and model else {}
    with working(f"parsing the command set ({parser} parser)"):
        res = run_parse_bench(commands or COMMANDS_FILE, parser, **options)
    if json_out:
        print_json(res)
        return
    console.print(f"parse accuracy ({parser}): {res['accuracy'] * 100:.1f}% of {res['n']} commands on scenes "
                  f"{', '.join(res['scenes'])} ({res['ms_per_command']:.0f} ms per command)")
    for kind, acc in res["by_kind"].items():
        console.print(f"  {kind}: {acc * 100:.0f}%")
    for f in res["failures"]:
        console.print(f"[red]wrong[/] {f['scene']}: {f['text']!r}: {f['why']}")


@app.command("allegro")
@run_cli
def allegro(
    seconds: Annotated[float, typer.Option(help="Streaming time (s).")] = 3.0,
    json_out: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """The Allegro CAN driver against its firmware simulator (python-can virtual bus, 30 Hz sine targets).

    Goals on a 2-core CPU: joint state at the hand's 333 Hz, no dropped sets, reaction (last pose frame to
    last torque frame) p95 < 3 ms; each is reported PASS or FAIL (`goals` and `pass` in the JSON).

    Examples:
      dexmove bench allegro --json
    """
    from hardware.drivers.allegro_bench import (
        bench_allegro,  # lazy: only this command needs it (`dexmove --help` stays fast)
    )

    with working(f"streaming to the Allegro firmware simulator for {seconds:g} s"):
        res = bench_allegro(seconds)
    if json_out:
        print_json(res)
        return
    console.print(f"joint state {res['state_rate_hz']:.0f} Hz, dropped sets {res['dropped_cycles']}, faults "
                  f"{res['faults'] or 'none'}")
    console.print(f"reaction: median {res['reaction_ms_median']:.2f} ms, p95 {res['reaction_ms_p95']:.2f} ms, "
                  f"max {res['reaction_ms_max']:.2f} ms")
    console.print(f"tracking error (1 Hz sine, simulated joints): rms {res['tracking_error_rad_rms']:.3f} rad, "
                  f"max {res['tracking_error_rad_max']:.3f} rad")
    for g in res["goals"].values():
        console.print(f"{'[green]PASS[/]' if g['ok'] else '[red]FAIL[/]'} {g['goal']}: measured {g['value']:.4g}")
    console.print("[green]every goal met[/]" if res["pass"] else "[red]some goals were not met[/]")


@app.command("eval")
@run_cli
def eval_bench(
    method: Annotated[str, typer.Option(help="Evaluation method.")] = "single_contact_push",
    trials: Annotated[int, typer.Option(help="Trials per object, for each worker count (the total is printed "
                                             "before starting).")] = 2,
    workers: Annotated[str, typer.Option(help="Comma-separated worker counts to compare.")] = "1,2",
    objects: Annotated[str | None, typer.Option(help="Comma-separated objects (default: all).")] = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Evaluation throughput: seconds per trial and speed-up with worker processes (same trials each run).

    Goal (issue 10): the suite at --trials 3 within 10 minutes with 2 workers on a 2-core machine.

    Examples:
      dexmove bench eval --json
      dexmove bench eval --trials 1 --workers 1,2 --objects book,mouse
    """
    from ..evaluation import SkillsBackend  # lazy: only this command needs it (`dexmove --help` stays fast)
    from ..evaluation.bench import (
        bench_eval,  # lazy: only this command needs it (`dexmove --help` stays fast)
    )
    from ..rig import load_scene_arg  # lazy: only this command needs it (`dexmove --help` stays fast)

    counts = tuple(int(w) for w in workers.split(",") if w.strip())
    names = tuple(o.strip() for o in objects.split(",") if o.strip()) if objects else None
    n_objects = len(names) if names else len(load_scene_arg(None).objects)
    total = trials * n_objects
    err_console.print(f"{trials} trials per object x {n_objects} objects = {total} trials per run; runs with "
                      f"{', '.join(map(str, counts))} worker(s): {total * len(counts)} trials in all")
    with working(f"evaluating {method}"):
        res = bench_eval(SkillsBackend(), method=method, trials=trials, workers=counts, objects=names)
    if json_out:
        print_json(res)
        return
    for r in res["runs"]:
        console.print(f"{r['workers']} worker(s): {r['trials']} trials in {r['wall_s']:.1f} s = {r['s_per_trial']:.2f} s/trial, "
                      f"{r['sim_s_per_wall_s']:.1f}x real time, speed-up {r['speedup']:.2f}")


@app.command("perception")
@run_cli
def perception_bench(
    objects: Annotated[str, typer.Option(help="Comma-separated objects.")] = "book,mouse,large can",
    repeats: Annotated[int, typer.Option(help="Clouds per object.")] = 3,
    json_out: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Object point-cloud latency on the simulated rig (three 640x480 cameras): capture and pipeline.

    Examples:
      dexmove bench perception --json
    """
    from ..benchmarks.perception import (
        bench_perception,  # lazy: only this command needs it (`dexmove --help` stays fast)
    )

    with working(f"perceiving {objects} ({repeats} clouds each)"):
        res = bench_perception([o.strip() for o in objects.split(",") if o.strip()], repeats=repeats)
    if json_out:
        print_json(res)
        return
    for name, r in res["objects"].items():
        console.print(f"{name}: {r['perception_ms']:.0f} ms a call as the skill makes it; whole frames: capture "
                      f"{r['capture_s']:.3f} s, cloud {r['cloud_s']:.3f} s ({r['points_before_sampling']} points "
                      "before sampling)")
    console.print(f"perception: {res['perception_ms']:.0f} ms a call (median over the objects)")


@app.command("tracker")
@run_cli
def tracker_bench(
    poses: Annotated[int, typer.Option(help="Seeded hand poses over the objects (the first: home).")] = 24,
    seed: Annotated[int, typer.Option(help="Seed of the hand poses and the model's errors.")] = 0,
    json_out: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """The simulated ArUco tracker model against the real ArUco driver on rendered markers, the hand in the way.

    Both see the built-in scene with the model's markers (textured for the driver) from the three cameras;
    reported: how often they agree on which objects are lost, their pose errors, the time of a read.

    Examples:
      dexmove bench tracker --poses 48 --json
    """
    from ..benchmarks.tracker import (
        bench_tracker,  # lazy: only this command needs it (`dexmove --help` stays fast)
    )

    with working(f"tracking with the model and the driver over {poses} hand poses"):
        res = bench_tracker(poses, seed)
    if json_out:
        print_json(res)
        return
    console.print(f"lost/seen agree on {100 * res['agreement']:.1f} % of {res['objects']} objects x {poses} poses "
                  f"(model only {res['model_only']}, driver only {res['driver_only']}); seen: model "
                  f"{100 * res['model_seen_rate']:.0f} %, driver {100 * res['driver_seen_rate']:.0f} %")
    console.print(f"errors (RMS): model {res['model_pos_rms_mm']} mm / {res['model_yaw_rms_deg']} deg, driver "
                  f"{res['driver_pos_rms_mm']} mm / {res['driver_yaw_rms_deg']} deg; a read: model "
                  f"{res['model_ms']} ms, driver {res['driver_ms']} ms")


@app.command("tasks")
@run_cli
def tasks_bench(
    skill: Annotated[str | None, typer.Option(help="Move skill (default: the task layer's default).")] = None,
    limit: Annotated[int | None, typer.Option(help="Run only the first N commands (the command set).")] = None,
    random: Annotated[int | None, typer.Option("--random", help="Instead of the command set: N seeded random "
                                               "desks, each with a layout and --commands commands.")] = None,
    seed: Annotated[int, typer.Option(help="Seed of the random desks.")] = 0,
    workers: Annotated[int, typer.Option(help="Worker processes for --random.")] = 1,
    commands: Annotated[int, typer.Option(help="Single commands per random desk.")] = 2,
    out: Annotated[str, typer.Option(help="Folder for --random: results.jsonl (resumable) and failures/ "
                                          "(scene + layout of each failed task, for dexmove tidy).")]
    = "runs/random_desks",
    json_out: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
    arm: ArmOpt = "floating",
    perception: PerceptionOpt = "camera",
) -> None:
    """Run tasks end to end in simulation, a fresh rig each: the command set, or --random N desks.

    The command set: every goal-producing command of the parser benchmark; reports the fraction whose every
    goal was reached. --random: seeded random desks of 5-9 objects (flat, tall, long, light, heavy,
    compound, mesh), judged on the simulator's true final state: task success, goals reached, neighbours
    disturbed, toppled, refused, wrong object, per category. Goal (issue 23): >= 90 % task success, a
    neighbour toppled in <= 2 % of tasks, no wrong-object move; the command set 100 %.

    Examples:
      dexmove bench tasks --skill single_contact_push --json
      dexmove bench tasks --random 100 --seed 0 --workers 2 --json
      dexmove bench tasks --arm fr3 --json
    """
    log_command_start(config={"skill": skill, "limit": limit, "random": random, "seed": seed, "workers": workers,
                              "arm": arm, "perception": perception})
    if random is not None:
        _random_desks(random, seed, workers, commands, out, skill, json_out, arm, perception)
        return
    from hardware.sim import (  # lazy: only this command needs it (`dexmove --help` stays fast)
        SimRigSettings,
        build_sim_rig,
    )
    from tasks import ExecutorConfig  # lazy: only this command needs it (`dexmove --help` stays fast)
    from tasks.run_bench import (
        run_execution_bench,  # lazy: only this command needs it (`dexmove --help` stays fast)
    )

    with Progress(console=err_console, transient=True) as bar:
        job = bar.add_task("commands", total=None)
        res = run_execution_bench(lambda scene: build_sim_rig(SimRigSettings(perception=perception, arm=arm),
                                                                 scene=scene)[1],
                                  config=ExecutorConfig(skill=skill), limit=limit,
                                  progress=lambda i, n, row: bar.update(job, completed=i, total=n))
    res["perception"] = perception
    if json_out:
        print_json(res)
        return
    console.print(f"{res['success_rate'] * 100:.1f}% of {res['n']} commands reached every goal "
                  f"({res['sim_s']:.0f} s simulated, {res['wall_s']:.0f} s wall, {perception} perception)")
    for f in res["failures"]:
        console.print(f"[red]failed[/] {f['scene']}: {f['text']!r}: {f['why']}")


def _random_desks(desks: int, seed: int, workers: int, commands: int, out: str, skill: str | None,
                  json_out: bool, arm: str, perception: str) -> None:
    from ..benchmarks.random_desks import (
        run_random_desks,  # lazy: only this command needs it (`dexmove --help` stays fast)
    )

    with Progress(*Progress.get_default_columns(), TextColumn("{task.fields[last]}"), TimeElapsedColumn(),
                  console=err_console, transient=True) as bar:
        job = bar.add_task("random desks", total=None, last="")

        def progress(done: int, total: int, rec: dict) -> None:
            bar.update(job, completed=done, total=total, last=f"{rec['key']}: {'ok' if rec['success'] else 'FAILED'}")

        res = run_random_desks(desks, seed, out, workers, commands, skill, on_task=progress, arm=arm,
                               perception=perception)
    if json_out:
        print_json(res)
        return
    pct = lambda v: "-" if v is None else f"{v * 100:.1f}%"  # noqa: E731
    console.print(f"{res['tasks']} tasks on {desks} random desks (seed {seed}, {res['perception']} perception): task success {pct(res['task_success'])}, "
                  f"goals reached {pct(res['goals_reached'])}, neighbours disturbed {pct(res['neighbours_disturbed'])}, "
                  f"toppled {pct(res['toppled'])}, refused {pct(res['refused'])}, wrong object {res['wrong_object']}, "
                  f"mean task {res['mean_task_s']} s (simulated)")
    for kind, row in res["per_category"].items():
        console.print(f"  {kind}: {row['goals']} goals, {pct(row['reached'])} reached")
    for f in res["failures"]:
        console.print(f"[red]failed[/] {f['key']}: {f['text'] or 'layout'}: {f['message']}")
    console.print(f"results and failures (replay with dexmove tidy): {res['out']}")

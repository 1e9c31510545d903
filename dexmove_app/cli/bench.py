"""``dexmove bench ...``: throughput benchmarks (timing targets live here, never in tests)."""

from __future__ import annotations

from typing import Annotated

import typer

from ._common import console, print_json, run_cli

app = typer.Typer(help="Benchmarks of the simulator and, later, the networks.", no_args_is_help=True)


@app.command("sim")
@run_cli
def sim(
    scene: Annotated[str | None, typer.Argument(help="Builtin scene name or YAML path (default: builtin).")] = None,
    seconds: Annotated[float, typer.Option(help="Simulated seconds per measurement.")] = 5.0,
    camera_frames: Annotated[int, typer.Option(help="Frames per camera for the fps figure (0 skips cameras).")] = 5,
    json_out: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Physics steps/s and real-time factors, with and without tactile + tracking at 30 Hz; camera fps apart.

    Goals on a 2-core CPU: physics alone >= 20x real time; with sensors >= 3x.

    Examples:
      dexmove bench sim --json
      dexmove bench sim fric_b --seconds 10 --camera-frames 0
    """
    from ..benchmarks import bench_sim
    from ..rig import load_scene_arg

    res = bench_sim(load_scene_arg(scene), seconds=seconds, camera_frames=camera_frames)
    if json_out:
        print_json(res)
        return
    console.print(f"scene {res['scene']}: timestep {res['timestep_ms']:.2f} ms, control {res['control_hz']:.0f} Hz")
    console.print(f"physics alone: {res['physics_steps_per_s']:.0f} steps/s = {res['realtime_factor']:.1f}x real time")
    console.print(f"with tactile + tracking at 30 Hz: {res['realtime_factor_with_sensors']:.1f}x real time")
    for k, v in res["camera_fps"].items():
        console.print(f"camera {k}: {v:.1f} fps (colour + depth + segmentation)")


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
    from ..synthesis.bench import bench_synth

    res = bench_synth(units=units, workers=workers, seed=seed)
    if json_out:
        print_json(res)
        return
    console.print(f"1 worker: {res['episodes_per_core_s']:.2f} episodes/core-s, replay acceptance "
                  f"{res['accept_rate']:.0%}, stage seconds {res['stage_seconds']}")
    if "multi" in res:
        m = res["multi"]
        console.print(f"{m['workers']} workers: {m['episodes_per_core_s']:.2f} episodes/core-s, speed-up {res['speedup']}x")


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
    for the sparse Lucas-Kanade tracker and for Farneback flow.

    Goals on a 2-core CPU: >= 600 frames/s (sparse LK), marker error <= 0.2 px, depth error <= 0.05 mm RMS.

    Examples:
      dexmove bench tactile --json
    """
    from ..tactile.bench import bench_tactile

    res = bench_tactile(num_frames=frames, seconds=seconds, seed=seed, calib_presses=calib_presses)
    if json_out:
        print_json(res)
        return
    console.print(f"sparse LK: {res['frames_per_s']:.0f} frames/s ({res['frames_per_cpu_s']:.0f} per CPU-s), marker "
                  f"error {res['marker_err_px']:.3f} px RMS, depth error {res['depth_err_mm']:.3f} mm RMS")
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
    from tasks.parse_bench import COMMANDS_FILE, run_parse_bench

    options = {"model": model} if parser == "llm" and model else {}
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
    last torque frame) p95 < 3 ms.

    Examples:
      dexmove bench allegro --json
    """
    from hardware.drivers.allegro_bench import bench_allegro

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

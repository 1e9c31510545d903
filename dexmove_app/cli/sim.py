"""``dexmove sim ...``: the simulated world - check it, look at it, dry-run it."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated

import typer

from hardware.errors import ConfigError

from ._common import console, err_console, print_json, run_cli

app = typer.Typer(help="The MuJoCo tabletop world and the simulated (dry-run) rig.", no_args_is_help=True)

SceneArg = Annotated[
    str | None,
    typer.Argument(help="Scene: a builtin name (default, fric_b) or a YAML file path. Default: the builtin scene."),
]


@app.command("check")
@run_cli
def check(
    scene: SceneArg = None,
    seconds: Annotated[float, typer.Option(help="Physics time to simulate with the hand still (s).")] = 1.0,
    json_out: Annotated[bool, typer.Option("--json", help="Print the report as JSON.")] = False,
) -> None:
    """Build the world, run physics with the hand still, report contacts, penetrations and NaNs.

    Exit 0 when the world is sound, 1 when a problem was found, 2 for a bad scene file.

    Examples:
      dexmove sim check
      dexmove sim check examples/scenes/demo_desk.yaml --json
    """
    from ..diagnostics import check_world  # lazy: only this command needs it (`dexmove --help` stays fast)
    from ..rig import load_scene_arg  # lazy: only this command needs it (`dexmove --help` stays fast)

    report = check_world(load_scene_arg(scene), seconds=seconds)
    if json_out:
        print_json(report.to_dict())
    else:
        console.print(f"[bold]scene[/] {report.scene}: {report.n_bodies} bodies, {report.n_geoms} geoms, "
                      f"{report.physics_steps} steps of {report.timestep_ms:.2f} ms")
        console.print(f"contacts at the end: {report.contacts_at_end} "
                      + ", ".join(f"{k}: {v}" for k, v in sorted(report.contact_summary.items())))
        console.print(f"max penetration: {report.max_penetration_m * 1e3:.3f} mm ({report.max_penetration_pair or '-'})")
        console.print(f"NaN: {'yes' if report.nan_detected else 'no'}; self-collisions: {len(report.self_collisions)}")
        for p in report.problems:
            err_console.print(f"[red]problem:[/] {p}")
        console.print("[green]sound[/]" if report.sound else "[red]NOT sound[/]")
    if not report.sound:
        raise typer.Exit(1)


@app.command("view")
@run_cli
def view(
    scene: SceneArg = None,
    snapshot: Annotated[Path | None, typer.Option(help="Write a PNG panel of the simulated cameras (colour, depth, "
                                                        "segmentation) instead of opening the viewer.")] = None,
) -> None:
    """Open the MuJoCo viewer when a display exists; otherwise (or with --snapshot) save camera PNGs.

    Examples:
      dexmove sim view
      dexmove sim view fric_b --snapshot out/fric_b.png
    """
    from hardware.sim import (  # lazy: only this command needs it (`dexmove --help` stays fast)
        SimRigSettings,
        build_sim_rig,
    )

    has_display = bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    world, rig = build_sim_rig(SimRigSettings(scene=scene, cameras=True))
    world.advance(0.2)
    if snapshot is None and has_display:
        import mujoco.viewer  # lazy: only this command needs it (`dexmove --help` stays fast)

        mujoco.viewer.launch(world.model, world.data)
        return
    from ..snapshots import save_panel  # lazy: only this command needs it (`dexmove --help` stays fast)

    path = snapshot or Path("dexmove_view.png")
    with rig:
        save_panel(rig, path)
    if snapshot is None:
        err_console.print("no display found: wrote camera snapshots instead of opening the viewer")
    console.print(f"wrote {path}")


@app.command("dryrun")
@run_cli
def dryrun(
    scene: SceneArg = None,
    obj: Annotated[str, typer.Option("--object", help="Object to push (name in the scene).")] = "book",
    push_cm: Annotated[float, typer.Option(help="Push distance along +x (cm).")] = 10.0,
    seed: Annotated[int, typer.Option(help="Simulation seed.")] = 0,
    snapshot_dir: Annotated[Path | None, typer.Option(help="Save camera PNGs here at the end.")] = None,
    video: Annotated[Path | None, typer.Option(help="Record a camera to this .mp4/.avi file.")] = None,
    video_camera: Annotated[str, typer.Option(help="Camera to record (elbow, left, right).")] = "elbow",
    video_fps: Annotated[float, typer.Option(help="Video frame rate (frames per simulated second).")] = 15.0,
    json_out: Annotated[bool, typer.Option("--json", help="Print the result as JSON.")] = False,
) -> None:
    """Simulated dry run on the built-in scene: a scripted push through every simulated device.

    Approaches the object, descends, pushes it away from the robot and retreats at 30 Hz, reading the
    tracker and the tactile fingertips. Exit 0 if the object moved at least half the push, else 1.

    Examples:
      dexmove sim dryrun
      dexmove sim dryrun --object "large can" --push-cm 8 --snapshot-dir out/
      dexmove sim dryrun --video out/dryrun.mp4
    """
    from hardware.sim import (  # lazy: only this command needs it (`dexmove --help` stays fast)
        SimRigSettings,
        build_sim_rig,
    )

    from ..dryrun import (  # lazy: only this command needs it (`dexmove --help` stays fast)
        DryRunConfig,
        run_dryrun,
    )

    world, rig = build_sim_rig(SimRigSettings(scene=scene, seed=seed,
                                              cameras=snapshot_dir is not None or video is not None))
    recorder = None
    if video is not None:
        from dexmove.recording.video import (  # lazy: only this command needs it (`dexmove --help` stays fast)
            RecordingClock,
            VideoRecorder,
        )

        if video_camera not in rig.cameras:
            raise ConfigError(f"--video-camera {video_camera!r}: no such camera; cameras: {sorted(rig.cameras)}")
        if video_fps <= 0:
            raise ConfigError(f"--video-fps must be > 0, got {video_fps}")
        cam = rig.cameras[video_camera]
        recorder = VideoRecorder(video, video_fps, (cam.intrinsics.width, cam.intrinsics.height))
        rig.clock = RecordingClock(rig.clock, cam, recorder)

    def on_event(phase: str, info: dict) -> None:
        if not json_out and phase != "done":
            err_console.print(f"[cyan]{phase}[/] t={world.time:.2f}s")

    try:
        with rig:
            result = run_dryrun(rig, world.scene, DryRunConfig(object=obj, push_m=push_cm / 100.0), on_event,
                                snapshot_dir)
    finally:
        if recorder is not None:
            recorder.close()
    if json_out:
        print_json(result.to_dict())
    else:
        console.print(f"{result.object}: moved {result.displacement_m * 100:.1f} cm "
                      f"(commanded {result.commanded_push_m * 100:.1f} cm) in {result.duration_s:.1f} s simulated, "
                      f"{result.control_steps} control steps at 30 Hz")
        console.print("fingertip contact during the push (index, middle, ring, thumb): "
                      + ", ".join(f"{100 * c:.0f}%" for c in result.contact_fraction_per_finger))
        console.print("max indentation G (mm): " + ", ".join(f"{d:.2f}" for d in result.max_depth_mm_per_finger))
        for s in result.snapshots:
            console.print(f"wrote {s}")
        if recorder is not None:
            console.print(f"wrote {video} ({recorder.frames} frames)")
        console.print("[green]dry run OK[/]" if result.moved else "[red]the object did not move as commanded[/]")
    if not result.moved:
        raise typer.Exit(1)

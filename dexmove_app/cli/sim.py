"""``dexmove sim ...``: the simulated world - check it, look at it, dry-run it."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated

import typer

from hardware.errors import ConfigError

from ._common import PerceptionOpt, console, err_console, log_command_start, print_json, run_cli
from .run import ArmOpt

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
    arm: ArmOpt = "floating",
) -> None:
    """Open the MuJoCo viewer when a display exists; otherwise (or with --snapshot) save camera PNGs.

    Examples:
      dexmove sim view
      dexmove sim view fric_b --snapshot out/fric_b.png
      dexmove sim view --arm fr3 --snapshot out/fr3.png
    """
    from hardware.sim import (  # lazy: only this command needs it (`dexmove --help` stays fast)
        SimRigSettings,
        build_sim_rig,
    )

    has_display = bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    world, rig = build_sim_rig(SimRigSettings(scene=scene, cameras=True, arm=arm))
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


DRYRUN_DIR = Path("dexmove-dryrun")
"""Where the dry run writes its video and GIF unless told otherwise."""


@app.command("dryrun")
@run_cli
def dryrun(
    scene: SceneArg = None,
    command: Annotated[str | None, typer.Option("--command", "-c", help="The language command (default: "
                                                "'move the large can to region 2 and the book next to it').")] = None,
    skill: Annotated[str | None, typer.Option(help="Skill that moves the objects (default: move_object_to_pose, "
                                                   "DexMove).")] = None,
    seed: Annotated[int, typer.Option(help="Simulation seed.")] = 0,
    video: Annotated[Path | None, typer.Option(help="Video file (.mp4/.avi; default: dexmove-dryrun/dryrun.mp4, "
                                                    "none with --scripted).")] = None,
    gif: Annotated[Path | None, typer.Option(help="Small GIF of the run (default: dexmove-dryrun/dryrun.gif, none "
                                                  "with --scripted).")] = None,
    no_video: Annotated[bool, typer.Option("--no-video", help="Write neither the video nor the GIF.")] = False,
    video_camera: Annotated[str, typer.Option(help="Camera to film from (elbow, left, right).")] = "elbow",
    video_fps: Annotated[float, typer.Option(help="Video frame rate (frames per simulated second).")] = 15.0,
    rerun: Annotated[Path | None, typer.Option("--rerun", help="Also write a rerun recording (.rrd) of the run "
                                                               "(`dexmove replay FILE`).")] = None,
    scripted: Annotated[bool, typer.Option("--scripted", help="The scripted straight push instead (no language, no "
                                                              "learned skill): a plumbing and physics check.")] = False,
    obj: Annotated[str, typer.Option("--object", help="--scripted: object to push (name in the scene).")] = "book",
    push_cm: Annotated[float, typer.Option(help="--scripted: push distance along +x (cm).")] = 10.0,
    snapshot_dir: Annotated[Path | None, typer.Option(help="--scripted: save camera PNGs here at the end.")] = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print the result as JSON.")] = False,
    perception: PerceptionOpt = "camera",
) -> None:
    """Simulated dry run on the built-in scene: a language command carried out by the DexMove skill.

    Parses the command against the tracked scene, prints the goals, moves the objects with the DexMove
    skill (contact policy, TaFo-Net, DexMove-Policy at 30 Hz), prints each object's start -> final pose and
    the result, and films it with an overlay (targets, phase, per-finger force bars): a video and a small
    GIF. The recording renders the world itself, so it cannot change what the skill perceives. Exit 0 when
    every goal was reached, 1 when not, 2 for a command that does not parse or cannot be planned.

    With --scripted: the scripted straight push of one object through every simulated device (exit 0 if
    it moved at least half the push).

    Examples:
      dexmove sim dryrun
      dexmove sim dryrun --command "move the small can 10 cm forward" --rerun out/dryrun.rrd
      dexmove sim dryrun --scripted --object "large can" --push-cm 8 --snapshot-dir out/
    """
    from hardware.sim import (  # lazy: only this command needs it (`dexmove --help` stays fast)
        SimRigSettings,
        build_sim_rig,
    )

    from ..viz import make_watch  # lazy: only this command needs it (`dexmove --help` stays fast)
    from ..viz.video import VideoConfig  # lazy: only this command needs it (`dexmove --help` stays fast)

    if not scripted and not no_video:
        video = video or DRYRUN_DIR / "dryrun.mp4"
        gif = gif or DRYRUN_DIR / "dryrun.gif"
    if no_video:
        video = gif = None
    if video is not None and video.suffix.lower() not in (".mp4", ".avi"):
        raise ConfigError(f"--video {video}: unsupported extension {video.suffix!r}; use one of ['.avi', '.mp4']")
    log_command_start(seed=seed, config={"scene": scene, "command": command, "skill": skill, "scripted": scripted})
    settings = SimRigSettings(scene=scene, seed=seed, perception="model", cameras=snapshot_dir is not None) if scripted \
        else SimRigSettings(scene=scene, seed=seed, perception=perception)  # the scripted push perceives nothing
    world, rig = build_sim_rig(settings)
    vcfg = VideoConfig(camera=video_camera, fps=video_fps, overlay=not scripted)
    if scripted:
        _scripted(world, rig, obj, push_cm, snapshot_dir, json_out,
                  make_watch(world, world.scene, video, gif, rerun, video_config=vcfg), video, gif, rerun)
        return
    from ..dryrun import (  # lazy: only this command needs it (`dexmove --help` stays fast)
        DEFAULT_COMMAND,
        run_language_dryrun,
    )
    from ..events import log_event  # lazy: only this command needs it (`dexmove --help` stays fast)
    from .run import print_event  # lazy: only this command needs it (`dexmove --help` stays fast)

    text = command or DEFAULT_COMMAND
    watch = make_watch(world, world.scene, video, gif, rerun, forward=log_event if json_out else print_event,
                       video_config=vcfg, recording_name=f"dexmove sim dryrun: {text}")
    if not json_out:
        err_console.print(f"[bold]dry run[/] on scene {world.scene.name!r}: {text!r}")
    with rig, watch.attached(rig):
        result = run_language_dryrun(rig, text, skill=skill, events=watch.task_event)
    written = [p for p in (video, gif, rerun) if p is not None]
    if json_out:
        print_json({**result.to_dict(), "files": [str(p) for p in written]})
    else:
        _print_language_dryrun(result, written)
    if not result.success:
        raise typer.Exit(1)


def _pose(p) -> str:
    """``(x, y, yaw)`` in m, m, deg as the dry run prints it."""
    return f"({p[0]:+.3f}, {p[1]:+.3f}, {p[2]:+.0f})"


def _print_language_dryrun(result, written: list[Path]) -> None:
    console.print("[bold]goals[/]")
    for g in result.goals:
        console.print(f"  {g['object']} -> x {g['x']:+.3f} m, y {g['y']:+.3f} m, yaw {g['yaw_deg']:+.1f} deg  "
                      f"[dim]({g['explanation']})[/]")
    console.print("[bold]objects[/] (x m, y m, yaw deg)")
    for o in result.objects:
        line = f"  {o.object}: {_pose(o.start)} -> {_pose(o.final)}, moved {o.moved_m * 100:.1f} cm"
        if o.target is not None:
            mark = "[green]reached[/]" if o.reached else "[red]missed[/]"
            line += f"; target {_pose(o.target)}: {mark} ({o.pos_err_m * 100:.1f} cm, {o.yaw_err_deg:.1f} deg)"
        else:
            line += " [yellow](not a goal)[/]"
        console.print(line)
    for p in written:
        size = p.stat().st_size if p.exists() else 0
        console.print(f"wrote {p} ({size / 1e6:.2f} MB)")
    moved = " and ".join(o.object for o in result.objects if o.target is not None)
    style = "green" if result.success else "red"
    who = "DexMove skill (move_object_to_pose)" if result.skill == "move_object_to_pose" else f"{result.skill} skill"
    console.print(f"[{style}]{result.status}[/]: the {who} "
                  f"{'moved' if result.success else 'did not get'} {moved} "
                  f"{'to their targets' if result.success else 'to every target'} in {result.sim_s:.1f} s simulated "
                  f"({result.wall_s:.1f} s wall, {result.perception} perception) - {result.message}")


def _scripted(world, rig, obj: str, push_cm: float, snapshot_dir: Path | None, json_out: bool, watch,
              video: Path | None, gif: Path | None, rerun: Path | None) -> None:
    """``--scripted``: the straight push of :func:`dexmove_app.dryrun.run_dryrun`."""
    from ..dryrun import (  # lazy: only this command needs it (`dexmove --help` stays fast)
        DryRunConfig,
        run_dryrun,
    )

    def on_event(phase: str, info: dict) -> None:
        watch.state.phase = "" if phase == "done" else phase
        if not json_out and phase != "done":
            err_console.print(f"[cyan]{phase}[/] t={world.time:.2f}s")

    with rig, watch.attached(rig):
        result = run_dryrun(rig, world.scene, DryRunConfig(object=obj, push_m=push_cm / 100.0), on_event,
                            snapshot_dir)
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
        for p in (video, gif, rerun):
            if p is not None:
                console.print(f"wrote {p}")
        console.print("[green]dry run OK[/]" if result.moved else "[red]the object did not move as commanded[/]")
    if not result.moved:
        raise typer.Exit(1)

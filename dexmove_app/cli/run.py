"""``dexmove run TEXT``: parse a language command and execute it (simulation unless --hardware)."""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.text import Text

from hardware.errors import ConfigError

from ..events import event_lines
from ._common import console, err_console, print_json, run_cli
from .parse import CacheOpt, ModelOpt, ParserOpt, parser_options

__all__ = ["build_task_rig", "print_event", "report_and_exit", "run"]

SimOpt = Annotated[bool, typer.Option("--sim/--no-sim", help="Run in simulation (the default without --hardware).")]
HardwareOpt = Annotated[Path | None, typer.Option("--hardware", help="Hardware configuration file (real robot).")]
VideoOpt = Annotated[Path | None, typer.Option("--video", help="Record the elbow camera to this .mp4/.avi (sim).")]
SkillOpt = Annotated[str | None, typer.Option(
    "--skill", help="Skill that moves the objects (default: move_object_to_pose, DexMove, the task layer's DEFAULT_SKILL; single_contact_push for the faster pusher, or an installed plugin's move skill: docs/plugins.md).")]
AttemptsOpt = Annotated[int, typer.Option("--max-attempts", help="Failed moves allowed per object before giving up.")]
SeedOpt = Annotated[int, typer.Option(help="Simulation seed.")]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print goals and results as JSON.")]


@contextmanager
def build_task_rig(scene: Any, sim: bool, hardware: Path | None, video: Path | None, seed: int,
                   cameras: bool = False):
    """A connected rig on ``scene`` (a Scene): simulated by default; with ``video`` the elbow camera records."""
    from hardware.sim import (  # lazy: only this command needs it (`dexmove --help` stays fast)
        SimRigSettings,
        build_sim_rig,
    )

    from ..rig import build_rig  # lazy: only this command needs it (`dexmove --help` stays fast)

    if hardware is not None:
        rig = build_rig("hardware", hardware_config=hardware, scene=scene)
    elif not sim:
        raise ConfigError("--no-sim needs --hardware CONFIG (the real robot); without it DexMove simulates")
    else:
        _, rig = build_sim_rig(SimRigSettings(seed=seed, cameras=cameras or video is not None), scene=scene)
    recorder = None
    if video is not None:
        from dexmove.recording.video import (  # lazy: only this command needs it (`dexmove --help` stays fast)
            RecordingClock,
            VideoRecorder,
        )

        cam = rig.cameras["elbow"]
        recorder = VideoRecorder(video, 15.0, (cam.intrinsics.width, cam.intrinsics.height))
        rig.clock = RecordingClock(rig.clock, cam, recorder)
    try:
        with rig:
            yield rig
    finally:
        if recorder is not None:
            recorder.close()
            err_console.print(f"wrote {video} ({recorder.frames} frames)")


def print_event(e: Any) -> None:
    """Human-readable progress on stderr (:func:`dexmove_app.events.event_lines`)."""
    for line in event_lines(e):
        err_console.print(Text(line.text, line.style))


def report_and_exit(goals: list, report: Any, json_out: bool) -> None:
    out = {"goals": [g.to_dict() for g in goals], "results": [r.to_dict() for r in report.results],
           "success": report.success, "status": report.status, "final": report.final, "message": report.message,
           "skill": report.skill}
    if json_out:
        print_json(out)
    else:
        style = "green" if report.success else "red"
        console.print(f"[{style}]{report.status}[/]: {report.message}")
    if not report.success:
        raise typer.Exit(1)


def run(
    text: Annotated[str, typer.Argument(help="The command, e.g. 'move the blue book to region 1'.")],
    scene: Annotated[str | None, typer.Option(help="Scene: builtin name (default, fric_b, workshop) or YAML path.")] = None,
    sim: SimOpt = True,
    hardware: HardwareOpt = None,
    parser: ParserOpt = "offline",
    model: ModelOpt = None,
    llm_cache: CacheOpt = None,
    skill: SkillOpt = None,
    max_attempts: AttemptsOpt = 3,
    seed: SeedOpt = 0,
    video: VideoOpt = None,
    json_out: JsonOpt = False,
) -> None:
    """Parse a language command and execute it (simulation by default).

    Plans the moves, pushes, verifies, retries and reports each step. The command is grounded against the tracked poses; an unknown or ambiguous reference exits 2
    before anything moves. Exit 0 when every goal was reached, 1 when the task ran and failed.

    Examples:
      dexmove run "move the large can 10 cm forward" --json
      dexmove run "sort the cans by size"
      dexmove run "hand the drill to bob grip first" --scene workshop --video out/handover.mp4
    """
    _run(text, scene, sim, hardware, parser, model, llm_cache, skill, max_attempts, seed, video, json_out)


@run_cli
def _run(text, scene, sim, hardware, parser, model, llm_cache, skill, max_attempts, seed, video, json_out) -> None:
    from tasks import (  # lazy: only this command needs it (`dexmove --help` stays fast)
        ExecutorConfig,
        TaskExecutor,
        run_command,
    )

    from ..rig import load_scene_arg  # lazy: only this command needs it (`dexmove --help` stays fast)

    options = parser_options(parser, model, llm_cache)
    scene_obj = load_scene_arg(scene)
    with build_task_rig(scene_obj, sim, hardware, video, seed, cameras=parser == "llm") as rig:
        ex = TaskExecutor(rig, ExecutorConfig(skill=skill, max_attempts=max_attempts), print_event)
        goals, report = run_command(rig, text, parser, executor=ex, **options)
    report_and_exit(goals.goals, report, json_out)

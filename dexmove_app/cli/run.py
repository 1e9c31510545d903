"""``dexmove run TEXT``: parse a language command and execute it (simulation unless --hardware)."""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.text import Text

from hardware.errors import ConfigError
from hardware.interfaces.arm import ArmKind
from hardware.rig import Perception

from ..events import event_lines, log_event
from ._common import PerceptionOpt, console, err_console, log_command_start, print_json, run_cli
from .parse import CacheOpt, ModelOpt, ParserOpt, parser_options

__all__ = ["TaskRig", "build_task_rig", "print_event", "report_and_exit", "run"]

SimOpt = Annotated[bool, typer.Option("--sim/--no-sim", help="Run in simulation (the default without --hardware).")]
HardwareOpt = Annotated[Path | None, typer.Option("--hardware", help="Hardware configuration file (real robot).")]
VideoOpt = Annotated[Path | None, typer.Option(
    "--video", help="Film the run (simulation) to this .mp4/.avi with the overlay: targets, phase, force bars. "
                    "Rendered from the world, apart from the skill's sensors: it changes nothing.")]
RerunOpt = Annotated[Path | None, typer.Option(
    "--rerun", help="Write a rerun recording (.rrd) of the run: the scene in 3D, point cloud, tactile fields, "
                    "forces, action chunks, phases (`dexmove replay FILE`).")]
SkillOpt = Annotated[str | None, typer.Option(
    "--skill", help="Skill that moves the objects (default: move_object_to_pose, DexMove, the task layer's DEFAULT_SKILL; single_contact_push for the faster pusher, or an installed plugin's move skill: docs/plugins.md).")]
AttemptsOpt = Annotated[int, typer.Option("--max-attempts", help="Failed moves allowed per object before giving up.")]
SeedOpt = Annotated[int, typer.Option(help="Simulation seed.")]
ArmOpt = Annotated[ArmKind, typer.Option(
    "--arm", help="Simulation: what carries the hand, floating (a free wrist) or fr3 (the Franka arm through IK, "
                  "targets it cannot reach clamped).")]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print goals and results as JSON.")]


@dataclass
class TaskRig:
    """A connected rig for a task command, the simulated world behind it (None on the real robot) and the
    watch of its run (pass ``watch.task_event`` as the executor's events)."""

    rig: Any
    world: Any
    watch: Any


@contextmanager
def build_task_rig(scene: Any, sim: bool, hardware: Path | None, seed: int, video: Path | None = None,
                   rerun: Path | None = None, name: str = "", arm: ArmKind = "floating",
                   perception: Perception = "camera") -> Iterator[TaskRig]:
    """A connected rig on ``scene`` (a Scene): simulated by default, the skill perceiving the objects as
    ``perception`` says (the hardware always by camera); ``video`` and ``rerun`` watch the run without taking part
    (:mod:`dexmove_app.viz`). The events are printed as they come."""
    from hardware.sim import (  # lazy: only this command needs it (`dexmove --help` stays fast)
        SimRigSettings,
        build_sim_rig,
    )

    from ..rig import build_rig  # lazy: only this command needs it (`dexmove --help` stays fast)
    from ..viz import make_watch  # lazy: only this command needs it (`dexmove --help` stays fast)

    if video is not None and video.suffix.lower() not in (".mp4", ".avi"):
        raise ConfigError(f"--video {video}: unsupported extension {video.suffix!r}; use one of ['.avi', '.mp4']")
    world = None
    if hardware is not None:
        rig = build_rig("hardware", hardware_config=hardware, scene=scene)
    elif not sim:
        raise ConfigError("--no-sim needs --hardware CONFIG (the real robot); without it DexMove simulates")
    else:
        world, rig = build_sim_rig(SimRigSettings(seed=seed, perception=perception, arm=arm), scene=scene)
    watch = make_watch(world, rig.scene, video, None, rerun, forward=print_event, recording_name=name)
    with rig, watch.attached(rig):
        yield TaskRig(rig, world, watch)
    for path in (video, rerun):
        if path is not None:
            err_console.print(f"wrote {path}")


def print_event(e: Any) -> None:
    """Human-readable progress on stderr (:func:`dexmove_app.events.event_lines`), and the same in the log."""
    for line in event_lines(e):
        err_console.print(Text(line.text, line.style))
    log_event(e)


def report_and_exit(goals: list, report: Any, json_out: bool, perception: Perception = "camera") -> None:
    """Print the outcome - every object that moved, start -> final, and the one summary line - or the whole
    report as JSON (with the ``perception`` the skill ran with); exit 1 unless the task succeeded."""
    if json_out:
        print_json({**report.to_dict(), "goals": [g.to_dict() for g in goals], "perception": perception})
    else:
        for line in outcome_lines(report):
            console.print(line)
        style = "green" if report.success else "red"
        console.print(Text.assemble((report.status, style), f": {report.message}"))
    if not report.success:
        raise typer.Exit(1)


def outcome_lines(report: Any) -> list[Text]:
    """One line per object that moved (or should have): ``book  (-0.150, -0.220, 0) -> (0.380, 0.280, 0)  placed``."""
    out = []
    style = {"placed": "green", "restored": "green", "failed": "red", "disturbed": "yellow", "toppled": "red"}
    for name, o in report.objects.items():
        if not o.moved and o.goal is None:
            continue
        a, b = o.start, o.final
        out.append(Text.assemble((f"{name}", "bold"), f"  ({a.x:+.3f}, {a.y:+.3f}, {math.degrees(a.yaw):+.0f} deg) -> "
                                 f"({b.x:+.3f}, {b.y:+.3f}, {math.degrees(b.yaw):+.0f} deg)  ",
                                 (o.status, style.get(o.status, "")), f"  {o.note}" if o.note else ""))
    return out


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
    arm: ArmOpt = "floating",
    perception: PerceptionOpt = "camera",
    video: VideoOpt = None,
    rerun: RerunOpt = None,
    json_out: JsonOpt = False,
) -> None:
    """Parse a language command and execute it (simulation by default).

    Plans the moves, pushes, verifies, retries and reports each step. The command is grounded against the
    tracked poses; an unknown or ambiguous reference exits 2 before anything moves. Exit 0 when every goal
    was reached, 1 when the task ran and failed.

    Examples:
      dexmove run "move the large can 10 cm forward" --json
      dexmove run "sort the cans by size"
      dexmove run "hand the drill to bob grip first" --scene workshop --video out/handover.mp4
      dexmove run "move the book 10 cm forward" --rerun out/book.rrd
    """
    _run(text, scene, sim, hardware, parser, model, llm_cache, skill, max_attempts, seed, video, rerun, json_out, arm,
         perception)


@run_cli
def _run(text, scene, sim, hardware, parser, model, llm_cache, skill, max_attempts, seed, video, rerun,
         json_out, arm="floating", perception="camera") -> None:
    from hardware.sim import ViewCamera  # lazy: only this command needs it (`dexmove --help` stays fast)
    from tasks import (  # lazy: only this command needs it (`dexmove --help` stays fast)
        ExecutorConfig,
        TaskExecutor,
        run_command,
    )

    from ..rig import load_scene_arg  # lazy: only this command needs it (`dexmove --help` stays fast)

    options = parser_options(parser, model, llm_cache)
    scene_obj = load_scene_arg(scene)
    config = ExecutorConfig(skill=skill, max_attempts=max_attempts)
    log_command_start(seed=seed, config={"text": text, "scene": scene_obj.name, "parser": parser, "executor": config,
                                         "hardware": hardware, "perception": perception if hardware is None else "camera"})
    with build_task_rig(scene_obj, sim, hardware, seed, video, rerun, name=f"dexmove run: {text}", arm=arm,
                        perception=perception) as t:
        image = None
        if parser == "llm" and t.world is not None:  # the image-text parser sees the elbow view, not a rig camera
            with ViewCamera(t.world, "elbow") as view:
                image = view.render()
        ex = TaskExecutor(t.rig, config, t.watch.task_event)
        goals, report = run_command(t.rig, text, parser, executor=ex, image=image, **options)
    report_and_exit(goals.goals, report, json_out, t.rig.perception)

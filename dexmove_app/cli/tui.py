"""``dexmove tui``: the terminal UI for language commands with a live view of the execution."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from hardware.errors import ConfigError

from ._common import PerceptionOpt, run_cli
from .parse import CacheOpt, ModelOpt, ParserOpt, parser_options
from .run import ArmOpt

__all__ = ["tui"]


def tui(
    scene: Annotated[str | None, typer.Option(
        help="Scene: builtin name (default, fric_b, workshop) or YAML path; with --hardware, the real table's.")] = None,
    hardware: Annotated[Path | None, typer.Option(
        "--hardware", help="Hardware configuration file: drive the real robot (goals are always confirmed).")] = None,
    layout: Annotated[Path | None, typer.Option(
        "--layout", help="Layout YAML to load at start (':tidy' or Ctrl+T runs it).")] = None,
    skill: Annotated[str | None, typer.Option(
        "--skill", help="Skill that moves the objects (default: move_object_to_pose, DexMove, the task layer's DEFAULT_SKILL; single_contact_push for the faster pusher, or an installed plugin's move skill: docs/plugins.md).")] = None,
    max_attempts: Annotated[int, typer.Option("--max-attempts", help="Failed moves allowed per object.")] = 3,
    confirm: Annotated[bool, typer.Option(
        "--confirm/--no-confirm", help="Ask before running parsed goals in simulation (always on hardware).")] = True,
    speed: Annotated[float, typer.Option(
        help="Simulation pace: simulated seconds per wall second (1 real time; 0 as fast as possible).")] = 1.0,
    seed: Annotated[int, typer.Option(help="Simulation seed.")] = 0,
    parser: ParserOpt = "offline",
    model: ModelOpt = None,
    llm_cache: CacheOpt = None,
    arm: ArmOpt = "floating",
    perception: PerceptionOpt = "camera",
) -> None:
    """Open the terminal UI: type language commands, watch the map, the skill phases and the fingertips.

    The screen shows a top-down map of the table (objects, targets, regions, the person), the execution
    panel (task step, skill phase perceive > contact > push > verify, progress, per-step results), the
    tactile panel (normal force and shear per finger), a log and a status bar (SIM or HARDWARE). Parsed
    goals are shown before anything moves, with a confirm step (always on hardware; --no-confirm skips it
    in simulation). Keys: Enter runs, Tab completes object and region names, Up/Down walk the history,
    Esc stops motion at once, Ctrl+T tidies to the loaded layout, Ctrl+Q quits. Meta commands:
    ':layout PATH', ':tidy [PATH]', ':clear' (release a stop), ':help'.

    Exit 0 when the UI is closed normally, 2 for bad options (scene, layout, hardware config).

    Examples:
      dexmove tui
      dexmove tui --scene workshop --no-confirm --speed 2
      dexmove tui --layout tasks/data/desk_tidy.yaml
      dexmove tui --hardware my_rig.yaml --scene my_desk.yaml   (see hardware/drivers/data/example_rig.yaml)
    """
    _tui(scene, hardware, layout, skill, max_attempts, confirm, speed, seed, parser, model, llm_cache, arm, perception)


@run_cli
def _tui(scene, hardware, layout, skill, max_attempts, confirm, speed, seed, parser, model, llm_cache,
         arm="floating", perception="camera") -> None:

    from ..tui import SessionConfig, run_tui  # lazy: only this command needs it (`dexmove --help` stays fast)

    if hardware is not None and not hardware.is_file():
        raise ConfigError(f"--hardware {hardware}: no such file")
    if layout is not None and not layout.is_file():
        raise ConfigError(f"--layout {layout}: no such file")
    config = SessionConfig(scene=scene, hardware=hardware, seed=seed, skill=skill, max_attempts=max_attempts,
                           parser=parser, parser_options=parser_options(parser, model, llm_cache),
                           confirm_in_sim=confirm, sim_speed=speed, layout=layout, arm=arm,
                           perception=perception)
    run_tui(config)

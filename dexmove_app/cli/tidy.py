"""``dexmove tidy LAYOUT``: relocate every object of a layout file to its place (simulation by default)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ._common import PerceptionOpt, console, log_command_start, print_json, run_cli
from .run import (
    ArmOpt,
    AttemptsOpt,
    HardwareOpt,
    JsonOpt,
    RerunOpt,
    SeedOpt,
    SimOpt,
    SkillOpt,
    VideoOpt,
    build_task_rig,
    report_and_exit,
)

__all__ = ["tidy"]


def tidy(
    layout: Annotated[Path, typer.Argument(help="Layout YAML: scene + targets (see docs/tasks.md).")],
    sim: SimOpt = True,
    hardware: HardwareOpt = None,
    skill: SkillOpt = None,
    max_attempts: AttemptsOpt = 3,
    seed: SeedOpt = 0,
    arm: ArmOpt = "floating",
    perception: PerceptionOpt = "camera",
    plan_only: Annotated[bool, typer.Option("--plan-only", help="Print the ordered moves; move nothing.")] = False,
    video: VideoOpt = None,
    rerun: RerunOpt = None,
    json_out: JsonOpt = False,
) -> None:
    """Tidy the desk to a layout file (all listed objects to their places).

    Orders the moves so nothing is pushed through anything else (occupied targets freed first, a
    parking spot on a cycle), pushes, verifies, re-plans after drift and retries. Exit 0 when every
    object is placed, 1 when the tidy ran and failed, 2 for a bad layout file (unknown object, off the
    table, two on one spot, malformed YAML).

    Examples:
      dexmove tidy tasks/data/desk_tidy.yaml --json
      dexmove tidy tasks/data/desk_tidy.yaml --plan-only
      dexmove tidy tasks/data/desk_tidy.yaml --video out/tidy.mp4 --rerun out/tidy.rrd
    """
    _tidy(layout, sim, hardware, skill, max_attempts, seed, plan_only, video, rerun, json_out, arm, perception)


@run_cli
def _tidy(layout, sim, hardware, skill, max_attempts, seed, plan_only, video, rerun, json_out, arm="floating",
          perception="camera") -> None:
    from tasks import (  # lazy: only this command needs it (`dexmove --help` stays fast)
        ExecutorConfig,
        SceneState,
        load_layout,
        plan_all,
    )
    from tasks import tidy as run_tidy  # lazy: only this command needs it (`dexmove --help` stays fast)

    lay = load_layout(layout)
    if plan_only:
        moves = plan_all(lay.scene, SceneState(lay.scene).poses, lay.targets)
        if json_out:
            print_json({"goals": [g.to_dict() for g in lay.goals()], "moves": [m.to_dict() for m in moves]})
        else:
            for i, m in enumerate(moves):
                console.print(f"{i + 1}. {m.kind} {m.object} -> ({m.target.x:+.3f}, {m.target.y:+.3f}) m - {m.reason}")
        return
    config = ExecutorConfig(skill=skill, max_attempts=max_attempts)
    log_command_start(seed=seed, config={"layout": str(layout), "executor": config, "hardware": hardware,
                                         "perception": perception if hardware is None else "camera"})
    with build_task_rig(lay.scene, sim, hardware, seed, video, rerun, name=f"dexmove tidy {layout}", arm=arm,
                        perception=perception) as t:
        report = run_tidy(t.rig, lay, config, t.watch.task_event)
    report_and_exit(lay.goals(), report, json_out, t.rig.perception)

"""``dexmove replay FILE.rrd``: open a rerun recording of a run in the rerun viewer (or say how to)."""

from __future__ import annotations

import shlex
import subprocess
from pathlib import Path
from typing import Annotated

import typer

from hardware.optional import require

from ._common import console, err_console, print_json, run_cli

__all__ = ["replay"]


@run_cli
def replay(
    recording: Annotated[Path, typer.Argument(help="A rerun recording written with --rerun (run, tidy, eval, "
                                                   "sim dryrun).")],
    summary: Annotated[bool, typer.Option("--summary", help="Only say what the recording holds; open nothing.")] = False,
    json_out: Annotated[bool, typer.Option("--json", help="Print what the recording holds as JSON; open "
                                                          "nothing.")] = False,
) -> None:
    """Open a rerun recording in the rerun viewer; without a display, say what it holds and how to open it.

    The recording is on the simulation clock (timeline `sim`): the scene in 3D (table, objects, hand links,
    targets, regions), the object point cloud, the tactile field per finger, the planned and measured forces
    G, the predicted action chunks and the phases.

    Examples:
      dexmove replay out/dryrun.rrd
      dexmove replay out/eval.rrd --summary
    """
    require("rerun", "dexmove replay (reading a rerun recording)")
    from ..viz.replay import (  # lazy: rerun-sdk is optional (the viz extra)
        has_display,
        summarize_recording,
        viewer_command,
    )

    info = summarize_recording(recording)
    command = viewer_command(recording)
    if json_out:
        print_json({**info.__dict__, "entities": info.entities, "viewer": command})
        return
    span = "-" if info.sim_start_s is None else f"{info.sim_start_s:.2f}-{info.sim_end_s:.2f} s"
    console.print(f"{recording}: {len(info.entities)} entities, {sum(info.rows.values())} rows, sim time {span}")
    if summary:
        for path in info.entities:
            console.print(f"  {path}: {info.rows[path]}")
        return
    if not has_display():
        err_console.print("no display here: copy the file to a machine with one and run "
                          f"`{shlex.join(['rerun', str(recording)])}` (pip install rerun-sdk), or serve it to a "
                          f"browser with `{shlex.join(['rerun', '--serve-web', str(recording)])}`")
        return
    console.print(f"opening: {shlex.join(command)}")
    subprocess.run(command, check=False)

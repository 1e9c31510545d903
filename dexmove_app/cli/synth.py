"""``dexmove synth``: trajectory synthesis (paper Sec. 3.1) into a resumable episode store."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from hardware.errors import ConfigError

from ._common import console, err_console, log_command_start, print_json, run_cli

app = typer.Typer()  # help: the callback's docstring (a help= here would hide its examples)


@app.callback(invoke_without_command=True)
@run_cli
def synth(
    out: Annotated[Path, typer.Option("--out", help="Dataset directory (created; must be empty or a dataset "
                                                    "to --resume).")],
    episodes: Annotated[int, typer.Option(help="Stop at this many stored episodes (accepted ones).")] = 100,
    scene: Annotated[str | None, typer.Option(help="Draw objects from this scene (builtin name or YAML path) "
                                                   "only. Default: the default scene mixed with procedural "
                                                   "objects.")] = None,
    random_objects: Annotated[int | None, typer.Option(
        "--random-objects", help="Draw procedural objects only, from a pool of K prototypes (0: a fresh one "
                                 "per unit).")] = None,
    workers: Annotated[int, typer.Option(help="Local worker processes (or Ray CPUs for a local Ray).")] = 1,
    ray: Annotated[str | None, typer.Option("--ray", help="Run on Ray: 'auto', 'host:port', or 'local' to "
                                                          "start one here.")] = None,
    resume: Annotated[bool, typer.Option(help="Continue an existing dataset with the settings and seed stored "
                                               "in it.")] = False,
    seed: Annotated[int, typer.Option(help="Seed; unit u draws from default_rng([seed, u]).")] = 0,
    wrist_only: Annotated[bool, typer.Option("--wrist-only", help="Fingers locked after contact (Appx. "
                                                                 "A.5.3 ablation).")] = False,
    keep_rejected: Annotated[bool, typer.Option(help="Store failed replays too (success=False).")] = False,
    arm_reach: Annotated[bool, typer.Option("--arm-reach", help="Keep only plans the FR3 at the simulated rig's "
                                                               "default base can follow.")] = False,
    camera_clouds: Annotated[bool, typer.Option("--camera-clouds", help="Also store each episode's camera cloud "
                                                "(three simulated depth cameras, realistic errors) beside the "
                                                "model cloud: point_cloud_camera.")] = False,
    preset_name: Annotated[str, typer.Option("--preset", help="Stage sizes: default, paper, tiny.")] = "default",
    json_out: Annotated[bool, typer.Option("--json", help="Print the final summary as JSON.")] = False,
) -> None:
    """Generate episodes until the dataset holds --episodes, with a progress bar.

    Examples:
      dexmove synth --out /work/datasets/synth_v1 --episodes 2000
      dexmove synth --out data/s --episodes 5000 --workers 2 --resume
      dexmove synth --out data/s --episodes 100 --random-objects 0 --ray local --workers 2
    """

    from dexmove.synthesis import (  # lazy: only this command needs it (`dexmove --help` stays fast)
        PRESETS,
        stored_settings,
        synthesize,
    )
    from dexmove.synthesis.config import (
        ObjectSourceConfig,  # lazy: only this command needs it (`dexmove --help` stays fast)
    )

    if preset_name not in PRESETS:
        raise ConfigError(f"--preset {preset_name!r} is unknown; known: {sorted(PRESETS)}")
    cfg = PRESETS[preset_name]
    objects = cfg.objects
    if scene is not None:
        objects = ObjectSourceConfig(scene=scene, procedural_fraction=0.0 if random_objects is None else 0.4,
                                     procedural_pool=random_objects or 0)
    elif random_objects is not None:
        if random_objects < 0:
            raise ConfigError(f"--random-objects must be >= 0, got {random_objects}")
        objects = ObjectSourceConfig(scene=None, procedural_fraction=1.0, procedural_pool=random_objects)
    cfg = cfg.with_overrides(objects=objects, wrist_only=wrist_only, keep_rejected=keep_rejected, arm_reach=arm_reach,
                             camera_clouds=camera_clouds)
    stored = stored_settings(out) if resume else None
    if stored is not None:  # continue with the dataset's own settings, whatever today's defaults are
        if stored != (cfg, seed):
            err_console.print(f"[yellow]--resume: continuing {out} with the settings and seed it was made with "
                              f"(seed {stored[1]}); the other synthesis options are ignored[/]")
        cfg, seed = stored
    log_command_start(seed=seed, config={"out": str(out), "episodes": episodes, "workers": workers, "ray": ray,
                                         "resume": resume, "synth": cfg})
    backend = "serial" if workers == 1 and ray is None else "local" if ray is None else "ray"
    address = None if ray in (None, "local") else ray
    columns = [TextColumn("[bold]synth[/]"), BarColumn(), TextColumn("{task.completed}/{task.total} episodes"),
               TextColumn("{task.fields[rate]}"), TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn()]
    with Progress(*columns, console=err_console, transient=False) as bar:
        task = bar.add_task("synth", total=episodes, rate="")

        def on_progress(p) -> None:
            acc = p.replay_ok / p.replayed if p.replayed else 0.0
            bar.update(task, completed=p.episodes,
                       rate=f"units {p.units}, replay accept {acc:.0%}, {p.rate_per_s:.2f} ep/s")

        prog = synthesize(out, cfg, episodes, seed=seed, backend=backend, workers=workers, resume=resume,
                          ray_address=address, on_progress=on_progress)
        bar.update(task, completed=prog.episodes)
    summary = {"out": str(out), "episodes": prog.episodes, "units_run": prog.units, "seconds": round(prog.elapsed_s, 2),
               "replay_accept_rate": round(prog.replay_ok / prog.replayed, 4) if prog.replayed else None}
    if json_out:
        print_json(summary)
    else:
        console.print(f"{out}: {prog.episodes} episodes ({prog.units} units this run, {prog.elapsed_s:.1f} s)")

"""``dexmove data ...``: inspect an episode dataset (counts, stage acceptance, histograms; render one),
build the open-loop trajectory library from it, relabel it, and export it to other formats (LeRobot)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import typer
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

from ._common import console, err_console, print_json, run_cli, working

app = typer.Typer(help="Inspect episode datasets made by `dexmove synth` or `dexmove record`, build the open-loop "
                       "trajectory library, and export them (LeRobot).",
                  no_args_is_help=True)


@app.command("info")
@run_cli
def info(
    path: Annotated[Path, typer.Argument(help="Dataset directory.")],
    json_out: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
    schema: Annotated[bool, typer.Option("--schema", help="Also print the schema: every array's shape, "
                                                          "dtype, unit, frame and paper symbol.")] = False,
) -> None:
    """Episodes, frames, size, acceptance rate at each stage, histograms of distance, yaw and force.

    Examples:
      dexmove data info /work/datasets/synth_v1
      dexmove data info /work/datasets/synth_v1 --json
    """
    from dexmove.synthesis.inspect import (
        dataset_info,  # lazy: only this command needs it (`dexmove --help` stays fast)
    )

    res = dataset_info(path)
    if json_out:
        print_json(res)
        return
    console.print(f"[bold]{res['path']}[/]: {res['episodes']} episodes, {res['frames']} frames, {res['units']} units, "
                  f"{res['size_bytes'] / 1e6:.1f} MB")
    st = res["stages"]
    console.print(f"contacts valid {st['contact_valid_rate']}, directions feasible {st['direction_feasible_rate']}, "
                  f"plans kept {st['plan_ok_rate']}, replays successful {st['replay_success_rate']}")
    if res.get("objects"):
        console.print("objects: " + ", ".join(f"{k} {v}" for k, v in res["objects"].items()))
    for name, h in res.get("histograms", {}).items():
        edges, counts = h["edges"], h["counts"]
        top = max(counts) or 1
        console.print(f"[bold]{name}[/]")
        for lo, hi, c in zip(edges[:-1], edges[1:], counts, strict=True):
            console.print(f"  {lo:8.3g} .. {hi:<8.3g} {'#' * int(round(30 * c / top)):<30} {c}")
    if schema:
        from dexmove.data.schema import (
            schema_table_markdown,  # lazy: only this command needs it (`dexmove --help` stays fast)
        )

        console.print(schema_table_markdown(), markup=False)


@app.command("show")
@run_cli
def show(
    path: Annotated[Path, typer.Argument(help="Dataset directory.")],
    episode: Annotated[int, typer.Option(help="Episode index.")] = 0,
    out: Annotated[Path, typer.Option(help="Output file: .mp4/.avi (video) or .png (frames + top-down plot).")] = Path(
        "episode.png"),
) -> None:
    """Re-simulate one episode from its stored commands and render it.

    Examples:
      dexmove data show /work/datasets/synth_v1 --episode 3 --out ep3.mp4
    """
    from dexmove.synthesis.inspect import (
        render_episode,  # lazy: only this command needs it (`dexmove --help` stays fast)
    )

    with working(f"re-simulating episode {episode} of {path}"):
        written = render_episode(path, episode, out)
    console.print(f"wrote {written}")


@app.command("library")
@run_cli
def library(
    path: Annotated[Path, typer.Argument(help="Dataset directory (synthesis episodes).")],
    out: Annotated[Path, typer.Option(help="Library directory to write (library.safetensors + library.json).")],
    max_episodes: Annotated[int, typer.Option(help="Successful episodes to keep (a seeded subset).")] = 150,
    max_frames: Annotated[int, typer.Option(help="Frames kept per episode.")] = 210,
    seed: Annotated[int, typer.Option(help="Seed of the subset.")] = 0,
    json_out: Annotated[bool, typer.Option("--json", help="Print a JSON summary.")] = False,
) -> None:
    """Build the open-loop baseline's trajectory library from successful episodes (``--method open_loop``).

    Examples:
      dexmove data library /work/datasets/synth_v1 --out dexmove/checkpoints/library
    """
    from dexmove.data import EpisodeStore  # lazy: only this command needs it (`dexmove --help` stays fast)
    from dexmove.data.library import (
        build_library,  # lazy: only this command needs it (`dexmove --help` stays fast)
    )

    lib = build_library(EpisodeStore.open(path), max_episodes=max_episodes, max_frames=max_frames, seed=seed)
    lib.save(out, source=str(path))
    summary = {"out": str(out), "episodes": len(lib), "frames": int(lib.length.sum()),
               "objects": sorted(set(lib.objects))}
    if json_out:
        print_json(summary)
    else:
        console.print(f"wrote {out}: {summary['episodes']} trajectories ({summary['frames']} frames) of "
                      f"{', '.join(summary['objects'])}")


@app.command("relabel")
@run_cli
def relabel(
    path: Annotated[Path, typer.Argument(help="Store with 'relabel' episodes (`dexmove record rollouts --method dagger`).")],
    out: Annotated[Path, typer.Option(help="Store to write (created; --resume continues it).")],
    max_jump: Annotated[float, typer.Option(help="Drop labels that move a joint more than this from the current command (rad).")] = 0.3,
    min_contacts: Annotated[int, typer.Option(help="Drop labels of frames with fewer fingers in contact.")] = 1,
    resume: Annotated[bool, typer.Option(help="Continue a partial copy made with the same settings.")] = False,
    json_out: Annotated[bool, typer.Option("--json", help="Print a JSON summary.")] = False,
) -> None:
    """Recompute DAgger labels with the memoryless replan expert (ReplanConfig(markov=True)) from each
    labelled frame's recorded state, dropping labels the expert has no sound answer for.

    Examples:
      dexmove data relabel /work/datasets/dagger_v2 --out /work/datasets/dagger_v2f
    """

    from skills.dexmove.replan import (  # lazy: only this command needs it (`dexmove --help` stays fast)
        ReplanConfig,
        ReplanPolicy,
    )

    from ..evaluation.rollouts import (
        relabel_store,  # lazy: only this command needs it (`dexmove --help` stays fast)
    )

    if max_jump <= 0 or min_contacts < 0:
        raise typer.BadParameter(f"--max-jump must be > 0 and --min-contacts >= 0, got {max_jump}, {min_contacts}")
    with Progress(TextColumn("relabel"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                  console=err_console, transient=json_out) as bar:
        task = bar.add_task("relabel", total=None)
        summary = relabel_store(path, out, lambda: ReplanPolicy(ReplanConfig(markov=True)), "replan(markov)",
                                max_jump_rad=max_jump, min_contacts=min_contacts, resume=resume,
                                progress=lambda n, total: bar.update(task, completed=n, total=total))
    if json_out:
        print_json(summary)
    else:
        console.print(f"wrote {out}: {summary['episodes']} episodes, {summary['labels']} labels kept, "
                      f"{summary['dropped']} dropped")


@app.command("export")
@run_cli
def export(
    path: Annotated[Path, typer.Argument(help="Dataset directory (a DexMove episode store).")],
    out: Annotated[Path, typer.Option(help="Directory to write (must not exist or be empty).")],
    format: Annotated[Literal["lerobot"], typer.Option("--format", help="Output format: 'lerobot' "
                                                       "(LeRobotDataset v3.0: parquet + meta/).")] = "lerobot",
    json_out: Annotated[bool, typer.Option("--json", help="Print a JSON summary.")] = False,
) -> None:
    """Export the episodes as a LeRobot dataset: state, action, the tactile field, forces, the object pose
    and one task string per episode (docs/data.md, "LeRobot export"). Needs pyarrow (the lerobot extra).

    Examples:
      dexmove data export /work/datasets/synth_v1 --format lerobot --out /work/datasets/synth_v1_lerobot
    """
    from dexmove.data.lerobot import (
        export_lerobot,  # lazy: needs pyarrow (the lerobot extra); only this command uses it
    )

    with Progress(TextColumn("export"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                  console=err_console, transient=json_out) as bar:
        task = bar.add_task("export", total=None)
        summary = export_lerobot(path, out, progress=lambda n, total: bar.update(task, completed=n, total=total))
    if json_out:
        print_json(summary.to_dict())
        return
    console.print(f"wrote {summary.out} (LeRobot v3.0): {summary.episodes} episodes, {summary.frames} frames, "
                  f"{summary.tasks} tasks, features {', '.join(summary.features)} in {summary.seconds:.1f} s")
    for key, why in summary.left_out.items():
        console.print(f"left out {key}: {why}")

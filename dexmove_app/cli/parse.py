"""``dexmove parse TEXT``: language command -> goals (nothing moves)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from hardware.errors import ConfigError

from ._common import console, print_json, run_cli

__all__ = ["parse", "parser_options"]

ParserOpt = Annotated[str, typer.Option("--parser", help="Goal parser backend: offline (default), llm, or an installed plugin's (docs/plugins.md).")]
ModelOpt = Annotated[str | None, typer.Option(
    "--model", help="llm parser: a local model folder or a model name in the local Hugging Face cache.")]
CacheOpt = Annotated[Path | None, typer.Option(
    "--llm-cache", help="llm parser: JSON file of cached responses (replayed offline, new ones added).")]


def parser_options(parser: str, model: str | None, llm_cache: Path | None) -> dict:
    """Keyword options for :func:`tasks.get_parser` from the CLI flags."""

    if parser != "llm":
        if model is not None or llm_cache is not None:
            raise ConfigError("--model and --llm-cache apply to --parser llm only")
        return {}
    if model is None:
        raise ConfigError("--parser llm needs --model PATH_OR_NAME (a local folder or a cached model)")
    return {"model": model, "cache_file": llm_cache}


def parse(
    text: Annotated[str, typer.Argument(help="The command, e.g. 'move the blue book to region 1'.")],
    scene: Annotated[str | None, typer.Option(help="Scene: builtin name (default, fric_b, workshop) or YAML path.")] = None,
    parser: ParserOpt = "offline",
    model: ModelOpt = None,
    llm_cache: CacheOpt = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print the goals as JSON.")] = False,
) -> None:
    """Parse a language command into goals (object, x, y, yaw); nothing moves.

    Goals are in the table frame (metres, degrees in the output).

    Grounds names, aliases, colours, shapes and sizes ("the big can", "the smaller one"), regions
    ("region 1"), sides ("left of the keyboard", "between A and B"), distances ("10 cm forward"),
    rotations ("by 45 degrees clockwise"), people ("hand it to the person") and "put it back".
    A misspelled name is read as the nearest name and said so ("did you mean 'book'?"); a word the desk
    does not have ("the laptop") is never mapped to another object: exit 2 with the candidates, as for an
    unknown or ambiguous reference. Nothing moves.

    Examples:
      dexmove parse "move the blue book to region 1" --json
      dexmove parse "hand the drill to alice grip first" --scene workshop
      dexmove parse "sort the cans by size"
    """
    run_parse(text, scene, parser, model, llm_cache, json_out)


@run_cli
def run_parse(text: str, scene: str | None, parser: str, model: str | None, llm_cache: Path | None,
              json_out: bool) -> None:
    from tasks import (  # lazy: only this command needs it (`dexmove --help` stays fast)
        SceneState,
        parse_command,
    )

    from ..rig import load_scene_arg  # lazy: only this command needs it (`dexmove --help` stays fast)

    goals = parse_command(text, SceneState(load_scene_arg(scene)), parser, **parser_options(parser, model, llm_cache))
    if json_out:
        print_json(goals.to_dict())
        return
    for note in goals.notes:
        console.print(f"[yellow]{note}[/]")
    for g in goals.goals:
        console.print(f"[bold]{g.object}[/] -> x {g.x:+.3f} m, y {g.y:+.3f} m, yaw {g.yaw_deg:+.1f} deg  "
                      f"[dim]({g.explanation})[/]")

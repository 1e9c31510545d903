"""Language commands end to end: parse against the tracked scene, then execute (``dexmove run``)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from hardware.rig import Rig
from skills import CancelToken

from .executor import ExecutorConfig, TaskEvent, TaskExecutor, TaskReport
from .goals import GoalSet
from .parsing import DEFAULT_PARSER, GoalParser, get_parser, parse_command

__all__ = ["run_command"]


def run_command(rig: Rig, text: str, parser: str | GoalParser = DEFAULT_PARSER, config: ExecutorConfig | None = None,
                events: Callable[[TaskEvent], None] | None = None, cancel: CancelToken | None = None,
                executor: TaskExecutor | None = None, image: np.ndarray | None = None,
                **parser_options: Any) -> tuple[GoalSet, TaskReport]:
    """Parse ``text`` against the rig's tracked scene (ClarificationError before anything moves), then run it.

    A parser that takes images (the llm backend) gets the elbow camera's colour image unless ``image`` is given.

    Pass the same ``executor`` for a session of commands so "it" and "put it back" refer to earlier ones."""
    ex = executor or TaskExecutor(rig, config, events, cancel)
    p = parser if isinstance(parser, GoalParser) else get_parser(parser, **parser_options)
    if image is None and p.takes_images and rig.cameras:
        cam = rig.cameras.get("elbow") or next(iter(rig.cameras.values()))
        image = cam.capture_color()  # (H, W, 3) uint8 RGB for image-text models
    goals = parse_command(text, ex.scene_state(), p, image)
    for note in goals.notes:  # e.g. a misspelled name taken for one: people see how the command was read
        ex.emit("info", message=note)
    return goals, ex.run(goals.goals)

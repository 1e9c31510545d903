"""Language commands end to end: parse against the tracked scene, then execute (``dexmove run``)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from hardware.rig import Rig
from skills import CancelToken

from .executor import ExecutorConfig, TaskEvent, TaskExecutor, TaskReport
from .goals import GoalSet
from .parsing import DEFAULT_PARSER, GoalParser, parse_command

__all__ = ["run_command"]


def run_command(rig: Rig, text: str, parser: str | GoalParser = DEFAULT_PARSER, config: ExecutorConfig | None = None,
                events: Callable[[TaskEvent], None] | None = None, cancel: CancelToken | None = None,
                executor: TaskExecutor | None = None, image: np.ndarray | None = None,
                **parser_options: Any) -> tuple[GoalSet, TaskReport]:
    """Parse ``text`` against the rig's tracked scene (ClarificationError before anything moves), then run it.

    Pass the same ``executor`` for a session of commands so "it" and "put it back" refer to earlier ones."""
    ex = executor or TaskExecutor(rig, config, events, cancel)
    goals = parse_command(text, ex.scene_state(), parser, image, **parser_options)
    return goals, ex.run(goals.goals)

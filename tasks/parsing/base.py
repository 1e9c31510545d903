"""The goal-parser interface and its registry: ``(text, scene state, optional camera image) -> GoalSet``.

Every backend returns goals whose objects exist in the scene and whose outlines stay on the table
(:func:`validate_goals`), or raises :class:`~tasks.goals.ClarificationError` / ConfigError; nothing moves
while parsing. Backends: ``offline`` (:mod:`tasks.parsing.offline`, the default, deterministic) and
``llm`` (:mod:`tasks.parsing.llm`, a local transformers model); installed packages add theirs through the
``dexmove.parsers`` entry points (:mod:`skills.plugins`), loaded when their name is first asked for.
"""

from __future__ import annotations

import abc
import importlib
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np

from hardware.errors import ConfigError, RegistryError
from hardware.scene import Scene
from skills.plugins import PARSER_GROUP, entry_point_names, find_plugin, load_all, load_plugin

from ..goals import ClarificationError, GoalSet, SceneState
from ..placement import on_table

__all__ = ["DEFAULT_PARSER", "MAX_COMMAND_CHARS", "GoalParser", "available_parsers", "get_parser",
           "load_parser_plugins", "parse_command", "register_parser", "validate_goals"]

DEFAULT_PARSER = "offline"
MAX_COMMAND_CHARS = 10_000
"""Longest command parsed: a sentence or a few; the parsers' work grows with the length."""
_BUILTIN_MODULES = {"offline": "tasks.parsing.offline", "llm": "tasks.parsing.llm"}
_REGISTRY: dict[str, type[GoalParser]] = {}


class GoalParser(abc.ABC):
    """Turns a command into goals. ``takes_images``: whether :meth:`parse` uses the camera image."""

    name: ClassVar[str] = ""
    takes_images: ClassVar[bool] = False

    @abc.abstractmethod
    def parse(self, text: str, state: SceneState, image: np.ndarray | None = None) -> GoalSet:
        """Goals for ``text`` in ``state``; ``image`` (H, W, 3) uint8 RGB is optional.

        Raises ClarificationError (unknown or ambiguous references) or ConfigError (no room, bad text)."""


def register_parser(name: str) -> Callable[[type[GoalParser]], type[GoalParser]]:
    def deco(cls: type[GoalParser]) -> type[GoalParser]:
        if name in _REGISTRY and _REGISTRY[name] is not cls:
            raise RegistryError(f"a goal parser named {name!r} is already registered")
        cls.name = name
        _REGISTRY[name] = cls
        return cls

    return deco


def available_parsers() -> list[str]:
    """Registered, built-in and installed plugin parsers (plugins are listed without being imported)."""
    return sorted(set(_REGISTRY) | set(_BUILTIN_MODULES) | set(entry_point_names(PARSER_GROUP)))


def load_parser_plugins() -> dict[str, str]:
    """Import every installed goal-parser plugin now; ``{name: problem}`` for those that cannot be used."""
    return load_all(PARSER_GROUP, "goal parser", GoalParser, _register, _registered, set(_BUILTIN_MODULES))


def _register(name: str, cls: type[GoalParser]) -> None:
    register_parser(name)(cls)


def _registered(name: str) -> bool:
    return name in _REGISTRY


def get_parser(name: str = DEFAULT_PARSER, **options: Any) -> GoalParser:
    """An instance of the parser ``name`` (built in, registered or from an installed plugin); RegistryError
    listing the known ones otherwise, :class:`~skills.plugins.PluginError` for a broken plugin."""
    if name not in _REGISTRY and name in _BUILTIN_MODULES:
        importlib.import_module(_BUILTIN_MODULES[name])
    if name not in _REGISTRY and (plugin := find_plugin(PARSER_GROUP, name)) is not None:
        load_plugin(plugin, "goal parser", GoalParser, _register, _registered)
    if name not in _REGISTRY:
        raise RegistryError(f"unknown goal parser {name!r}; known: {', '.join(available_parsers())}")
    return _REGISTRY[name](**options)


def validate_goals(goals: GoalSet, state: SceneState) -> GoalSet:
    """Check that every goal names a scene object (its primary name) and keeps its outline on the table."""
    state.check_goal_names(goals.goals)
    for g in goals.goals:
        obj = state.scene.object(g.object)
        if not on_table(state.scene, obj.footprint(g.pose)):
            hx, hy = state.scene.table.half_extents
            raise ConfigError(f"goal for {g.object!r} at ({g.x:.3f}, {g.y:.3f}) m puts it off the table "
                              f"(the table spans +-{hx:.2f} x +-{hy:.2f} m)")
    return goals


def parse_command(text: str, scene: Scene | SceneState, parser: str | GoalParser = DEFAULT_PARSER,
                  image: np.ndarray | None = None, **options: Any) -> GoalSet:
    """Parse ``text`` against ``scene`` (a Scene, its file poses, or a SceneState) with ``parser``."""
    if not text or not text.strip():
        raise ClarificationError("the command is empty; say what to move where, e.g. 'move the book to region 1'")
    if len(text) > MAX_COMMAND_CHARS:
        raise ConfigError(f"the command has {len(text)} characters; at most {MAX_COMMAND_CHARS} are read (say one "
                          "thing to do, or a few joined by 'and then')")
    state = scene if isinstance(scene, SceneState) else SceneState(scene)
    p = parser if isinstance(parser, GoalParser) else get_parser(parser, **options)
    return validate_goals(p.parse(text, state, image), state)

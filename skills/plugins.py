"""Skills and goal parsers from other installed packages, found through Python entry points.

A package declares its skill (or goal parser) in its ``pyproject.toml``; once it is installed, the name
works wherever DexMove takes a skill name (``--skill NAME`` on ``dexmove run``, ``tidy``, ``tui``,
``get_skill(NAME)`` in Python) or a parser name (``--parser NAME``, ``get_parser(NAME)``)::

    [project.entry-points."dexmove.skills"]
    nudge_sideways = "nudge_sideways.skill:NudgeSideways"     # NAME = "module:Class"

    [project.entry-points."dexmove.parsers"]
    my_parser = "my_package.parser:MyParser"

The entry point's name is the skill's name; it points at the class (a :class:`~skills.base.Skill` or
:class:`~tasks.parsing.base.GoalParser` subclass), which is registered under that name, or at a module
that registers it itself with ``@register_skill(NAME)`` / ``@register_parser(NAME)``.

**Lazily, one at a time.** Nothing is imported until a name is asked for that neither the registry nor
the built-ins know; then only the entry point of that name is loaded. Listing the available names
(:func:`entry_point_names`) reads the installed packages' metadata without importing them.

**A broken plugin** (an import error, a syntax error, an exception while importing, a class that is not
a skill) raises :class:`PluginError` - a :class:`~hardware.errors.RegistryError`, so the CLI prints one
line and exits 2 - naming the plugin, its entry point and its distribution, with the cause. It affects
only the name it provides: the other skills and plugins keep working. Built-in names cannot be taken
over by a plugin (the built-in wins; :func:`load_all` reports the clash).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from importlib import metadata
from typing import Any

from hardware.errors import RegistryError

__all__ = ["PARSER_GROUP", "SKILL_GROUP", "Plugin", "PluginError", "entry_point_names", "find_plugin", "load_all",
           "load_plugin"]

SKILL_GROUP = "dexmove.skills"
"""Entry-point group of skill plugins."""
PARSER_GROUP = "dexmove.parsers"
"""Entry-point group of goal-parser plugins."""


class PluginError(RegistryError):
    """A plugin could not be loaded; the message names it, its entry point, its distribution and the cause."""


@dataclass(frozen=True)
class Plugin:
    """One installed entry point: ``name = value`` in ``group``, from distribution ``dist`` (None if unknown)."""

    name: str
    value: str
    group: str
    dist: str | None
    entry_point: metadata.EntryPoint

    def describe(self) -> str:
        where = f" of the distribution {self.dist}" if self.dist else ""
        return f"entry point '{self.name} = {self.value}' in group {self.group!r}{where}"


def _plugins(group: str) -> dict[str, Plugin]:
    """The installed entry points of ``group`` by name; the first one on ``sys.path`` wins a duplicate."""
    out: dict[str, Plugin] = {}
    for ep in metadata.entry_points(group=group):
        if ep.name not in out:
            dist = getattr(ep, "dist", None)
            label = f"{dist.metadata['Name']} {dist.version}" if dist is not None else None
            out[ep.name] = Plugin(ep.name, ep.value, group, label, ep)
    return out


def entry_point_names(group: str) -> list[str]:
    """Names declared in ``group`` by the installed packages (nothing is imported)."""
    return sorted(_plugins(group))


def find_plugin(group: str, name: str) -> Plugin | None:
    """The installed entry point ``name`` of ``group``, or None."""
    return _plugins(group).get(name)


def load_plugin(plugin: Plugin, kind: str, base: type, register: Callable[[str, type], Any],
                registered: Callable[[str], bool]) -> None:
    """Import ``plugin`` and make sure it provides the ``kind`` (``"skill"``, ``"goal parser"``) named as
    its entry point: a ``base`` subclass is registered with ``register(name, cls)``; a module must have
    registered it itself (``registered(name)``). PluginError naming the plugin otherwise."""
    head = f"{kind} plugin {plugin.name!r} ({plugin.describe()})"
    try:
        obj = plugin.entry_point.load()
    except Exception as e:  # noqa: BLE001 - any failure inside a third-party import is the plugin's, reported as such
        raise PluginError(f"{head} failed to load: {type(e).__name__}: {e}") from None
    if isinstance(obj, type):
        if not issubclass(obj, base):
            raise PluginError(f"{head} points at {obj.__module__}.{obj.__qualname__}, which is not a "
                              f"{base.__name__} subclass")
        try:
            register(plugin.name, obj)
        except RegistryError as e:
            raise PluginError(f"{head} cannot be registered: {e}") from None
    if not registered(plugin.name):
        raise PluginError(f"{head} loaded, but no {kind} named {plugin.name!r} was registered; point the entry "
                          f"point at the class ('package.module:Class') or register it under that name")


def load_all(group: str, kind: str, base: type, register: Callable[[str, type], Any],
             registered: Callable[[str], bool], builtin: set[str]) -> dict[str, str]:
    """Load every plugin of ``group`` not loaded yet (``dexmove doctor``, tests); ``{name: problem}`` for
    those that fail or clash with a built-in name."""
    problems: dict[str, str] = {}
    for name, plugin in _plugins(group).items():
        if name in builtin:
            problems[name] = f"{kind} plugin {name!r} ({plugin.describe()}) is ignored: {name!r} is built in"
            continue
        if registered(name):
            continue
        try:
            load_plugin(plugin, kind, base, register, registered)
        except PluginError as e:
            problems[name] = str(e)
    return problems

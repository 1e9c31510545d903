"""How the evaluation makes the skill of a method: a :class:`SkillBackend`. The default,
:class:`SkillsBackend`, makes registered skills; tests pass their own (a skill with scripted planners).
A backend must be picklable (module-level) for ``workers > 1``."""

from __future__ import annotations

import importlib
from typing import Any, Protocol

from skills import Skill, get_skill

from .methods import MethodSpec

__all__ = ["SkillBackend", "SkillsBackend"]


class SkillBackend(Protocol):
    def make_skill(self, method: MethodSpec, options: dict[str, Any]) -> Skill:
        """The skill that runs ``method`` with ``options``."""
        ...


class SkillsBackend:
    """Registered skills: imports the method's module (which registers its skill), then ``get_skill``."""

    def make_skill(self, method: MethodSpec, options: dict[str, Any]) -> Skill:
        importlib.import_module(method.module)
        return get_skill(method.skill, **options)

"""Which skill moves the objects: one constant, with a fallback.

``DEFAULT_SKILL`` is the skill tasks use by default (see its docstring). :func:`make_skill` with no name
tries the names in ``SKILL_PREFERENCE`` in order and returns the first that is registered and can be
built (its module imports, its checkpoints load).
"""

from __future__ import annotations

import importlib
import importlib.util
from typing import Any

from hardware.errors import DexMoveError, RegistryError
from skills import Skill, available_skills, get_skill

__all__ = ["DEFAULT_SKILL", "SKILL_PREFERENCE", "make_skill"]

DEFAULT_SKILL = "single_contact_push"
"""The skill tasks use unless told otherwise: the planner-based single-contact pusher. The learned DexMove
skill (``move_object_to_pose``, ``--skill move_object_to_pose``) succeeds less or about as often in sim
(48.9 % / 62.2 % against 64.4 % / 64.4 % on the suite's Table 1 trials, Fric. A / B) and faster (8-12 s against
14-17 s), but is below its own 85 % benchmark; tasks switch to it once it is clearly ahead."""
SKILL_PREFERENCE: tuple[str, ...] = (DEFAULT_SKILL, "move_object_to_pose")
"""Tried in order when no skill is named."""


def _load(name: str) -> None:
    if name in available_skills():
        return
    module = f"skills.{name}"
    if importlib.util.find_spec(module) is not None:
        importlib.import_module(module)


def make_skill(name: str | None = None, **options: Any) -> Skill:
    """The skill ``name`` (importing ``skills.<name>`` if needed), or the first usable of SKILL_PREFERENCE."""
    if name:
        _load(name)
        return get_skill(name, **options)
    problems = []
    for cand in SKILL_PREFERENCE:
        try:
            _load(cand)
            return get_skill(cand, **options)
        except (DexMoveError, ImportError, OSError) as exc:
            problems.append(f"{cand}: {exc}")
    raise RegistryError(f"no move skill is usable ({'; '.join(problems)}); registered skills: {available_skills()}")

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
skill (``move_object_to_pose``, ``--skill move_object_to_pose``) is ahead of it on single moves in sim
(90-94 % on 120 benchmark trials per friction against 63.3 % for the pusher in the suite's Table 1; 7-9 s
against 12-17 s) and finishes the six-object desk tidy (4 of 4 seeds), but on the task benchmark
(``dexmove bench tasks``: the 99 goal-producing commands run end to end) it reaches 93 of 99 against the
pusher's 95. Besides the three commands the planner refuses for both, it misses three small turns or
corrections by a few millimetres or degrees (which three changes with each change to the loop: the
keyboard's 5 or 10 degree turn, the book's 14.5 degree or 30 degree turn, a screwdriver move): small
corrections near the goal are its weak point. Tasks switch when it is ahead there too."""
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

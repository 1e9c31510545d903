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

DEFAULT_SKILL = "move_object_to_pose"
"""The skill tasks use unless told otherwise: the learned DexMove skill. In sim it is ahead of the
planner-based single-contact pusher (``single_contact_push``) on single moves (93.2 % over 720 benchmark
trials, 7.6-7.9 s on seed 0, against 63.3 % for the pusher in the suite's Table 1 in 12-16 s) and on
the task benchmark (``dexmove bench tasks``, the 99 goal-producing commands end to end: 96 of 99 against
the pusher's 95; DexMove fails only the three commands the planner refuses for both). The pusher is
faster there (about half the wall time) and needs no checkpoints: ``--skill single_contact_push``, and
the fallback when the DexMove checkpoints cannot be loaded."""
SKILL_PREFERENCE: tuple[str, ...] = (DEFAULT_SKILL, "single_contact_push")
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

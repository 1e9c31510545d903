"""Which skill moves the objects: one constant, with a fallback that is never silent.

``DEFAULT_SKILL`` is the skill tasks use by default (see its docstring). :func:`choose_skill` with no name
builds it; only when its checkpoints are not installed at all (:class:`dexmove.errors.CheckpointsAbsent`)
does it fall back to the next of ``SKILL_PREFERENCE``, and it says so in the returned warning. A damaged
checkpoint, or a skill named explicitly that cannot be built, is an error (exit 2 in the CLI), and so is a
skill whose goals are not poses (:class:`~skills.move_goal.MoveGoal`): the task layer sends every skill a
``MoveGoal``. A skill from an installed plugin (``docs/plugins.md``) is chosen by its name like a built-in.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from dexmove.errors import CheckpointsAbsent
from hardware.errors import ConfigError, RegistryError
from skills import MoveGoal, Skill, available_skills, get_skill
from skills.base import skill_class

__all__ = ["DEFAULT_SKILL", "SKILL_PREFERENCE", "SkillChoice", "choose_skill", "make_skill"]

DEFAULT_SKILL = "move_object_to_pose"
"""The skill tasks use unless told otherwise: the learned DexMove skill. In sim it is ahead of the
planner-based single-contact pusher (``single_contact_push``) on single moves (93.2 % over 720 benchmark
trials, 7.6-7.9 s on seed 0, against 63.3 % for the pusher in the suite's Table 1 in 12-16 s) and on
the task benchmark (``docs/tasks.md``). The pusher is faster (about half the wall time) and needs no
checkpoints: ``--skill single_contact_push``, and the fallback, with a warning, when the DexMove
checkpoints are not installed at all. With no skill named, tall objects go to the pusher
(``ExecutorConfig.tall_skill``)."""
SKILL_PREFERENCE: tuple[str, ...] = (DEFAULT_SKILL, "single_contact_push")
"""Tried in order when no skill is named."""


@dataclass(frozen=True)
class SkillChoice:
    """The skill built, and a warning for people when it is not the one asked for (None otherwise)."""

    skill: Skill
    warning: str | None = None


def choose_skill(name: str | None = None, **options: Any) -> SkillChoice:
    """The skill ``name``; with no name the default, or - only when its checkpoints are absent - the next of
    ``SKILL_PREFERENCE``, with a warning saying why."""
    if name:
        goal_type = skill_class(name).goal_type
        if not issubclass(MoveGoal, goal_type):
            raise ConfigError(f"skill {name!r} takes {goal_type.__name__} goals, but tasks move objects to poses "
                              f"(MoveGoal): choose a skill that does, e.g. {', '.join(SKILL_PREFERENCE)}")
        return SkillChoice(get_skill(name, **options))
    absent: list[str] = []
    for cand in SKILL_PREFERENCE:
        try:
            skill = get_skill(cand, **options)
        except CheckpointsAbsent as exc:
            absent.append(f"{cand}: {exc}")
            continue
        warning = None if not absent else (f"using {cand} instead of {SKILL_PREFERENCE[0]}: " + "; ".join(absent))
        return SkillChoice(skill, warning)
    raise RegistryError(f"no move skill is usable ({'; '.join(absent)}); registered skills: {available_skills()}")


def make_skill(name: str | None = None, **options: Any) -> Skill:
    """The skill :func:`choose_skill` builds (its warning is dropped: callers that show people what runs use
    :func:`choose_skill`)."""
    return choose_skill(name, **options).skill

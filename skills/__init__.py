"""DexMove skills: task-level primitives (e.g. "move object to pose") built on the hardware interfaces.

Skills see only :mod:`hardware.interfaces` (through a :class:`hardware.rig.Rig`) and the DexMove stack,
never a concrete driver. :mod:`skills.base` holds the contract and the registry; one package per skill:
:mod:`skills.dexmove` (``move_object_to_pose``) and :mod:`skills.single_contact_push`, each imported when
it is first asked for. Installed packages add skills through the ``dexmove.skills`` entry points
(:mod:`skills.plugins`, ``docs/plugins.md``); a skill runs another with ``ctx.run_skill``.
"""

from .base import (
    CROWDED_REASON,
    TOPPLED_REASON,
    Cancelled,
    CancelToken,
    EventSink,
    Skill,
    SkillContext,
    SkillEvent,
    SkillGoal,
    SkillResult,
    available_skills,
    get_skill,
    load_skill_plugins,
    register_skill,
)
from .move_goal import MoveGoal, MoveSkill, check_move_goal, is_success, pose_errors, tolerance

__all__ = [
    "CROWDED_REASON", "CancelToken", "Cancelled", "EventSink", "MoveGoal", "MoveSkill", "Skill", "SkillContext",
    "SkillEvent", "SkillGoal", "SkillResult", "TOPPLED_REASON", "available_skills", "check_move_goal", "get_skill",
    "is_success", "pose_errors", "load_skill_plugins", "register_skill", "tolerance",
]

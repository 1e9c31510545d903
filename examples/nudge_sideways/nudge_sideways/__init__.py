"""An example DexMove skill plugin: ``nudge_sideways`` (:class:`~nudge_sideways.skill.NudgeSideways`),
declared in ``pyproject.toml`` under the ``dexmove.skills`` entry points."""

from .skill import NudgeGoal, NudgeSideways

__all__ = ["NudgeGoal", "NudgeSideways"]

"""DexMove tasks: language goal parsing and compositions of skills (sorting, handover, tidying).

Entry points: :func:`parse_command` (text -> goals), :func:`run_command` (parse and execute on a rig),
:func:`tidy` (a layout file), :class:`TaskExecutor` (goals -> verified moves, events, stop).
"""

from .commands import run_command
from .executor import ExecutorConfig, StepResult, TaskEvent, TaskExecutor, TaskReport
from .goals import ClarificationError, GoalSet, SceneState
from .handover import handover_goal
from .layout import Layout, LayoutError, load_layout, load_layout_text
from .parsing import available_parsers, get_parser, parse_command
from .planner import Move, PlanningError, plan_all
from .skill_choice import DEFAULT_SKILL, SKILL_PREFERENCE, SkillChoice, choose_skill, make_skill
from .sorting import assign_regions, sort_goals
from .tidy import tidy

__all__ = [
    "DEFAULT_SKILL", "SKILL_PREFERENCE", "ClarificationError", "ExecutorConfig", "GoalSet", "Layout",
    "LayoutError", "Move", "PlanningError", "SceneState", "StepResult", "TaskEvent", "TaskExecutor", "TaskReport",
    "assign_regions", "available_parsers", "get_parser", "handover_goal", "load_layout", "load_layout_text",
    "SkillChoice", "choose_skill", "make_skill", "parse_command", "plan_all", "run_command", "sort_goals", "tidy",
]

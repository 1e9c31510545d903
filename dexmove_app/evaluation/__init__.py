"""The evaluation harness behind ``dexmove eval``: deterministic trials, a method registry, a runner on
fresh simulated rigs (parallel, resumable) and success statistics with Wilson intervals.

>>> from dexmove_app.evaluation import available_methods, wilson_interval
>>> "single_contact_push" in available_methods()
True
>>> [round(v, 3) for v in wilson_interval(8, 10)]
[0.49, 0.943]
"""

from hardware.scene.loader import FRICTION_SCENES

from .backend import SkillBackend, SkillsBackend
from .methods import MethodSpec, available_methods, get_method, register_method
from .results import ResultsFile
from .runner import EvalConfig, run_eval, run_trial
from .stats import summarize, wilson_interval
from .trials import TrialConfig, TrialSpec, generate_trials, trial_for, trial_scene

__all__ = [
    "FRICTION_SCENES", "EvalConfig", "MethodSpec", "ResultsFile", "SkillBackend", "SkillsBackend", "TrialConfig", "TrialSpec",
    "available_methods", "generate_trials", "get_method", "register_method", "run_eval", "run_trial", "summarize",
    "trial_for", "trial_scene", "wilson_interval",
]

"""Trajectory synthesis (paper Sec. 3.1): contacts, feasible directions, force-conditioned trajectories,
IK recovery and physical replay, into a resumable episode store, serially, on local processes or Ray.

Entry points: :func:`synthesize` (the dataset), :func:`run_unit` (one work unit), :class:`SynthConfig`
and :data:`PRESETS`; ``dexmove synth`` / ``dexmove data`` / ``dexmove bench synth`` on the command line.
"""

import hardware.sim  # noqa: F401  (first: picks the headless GL backend before mujoco is imported)

from .config import PRESETS, SynthConfig, preset
from .parallel import BACKENDS, Progress, dataset_config, iter_units, stored_settings, synthesize
from .pipeline import STAGES, UnitResult, run_unit

__all__ = [
    "BACKENDS", "PRESETS", "Progress", "STAGES", "SynthConfig", "UnitResult", "dataset_config", "iter_units",
    "preset", "run_unit", "stored_settings", "synthesize",
]

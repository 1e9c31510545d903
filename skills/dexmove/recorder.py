"""What a recorder of the DexMove skill's push segments receives: how closed-loop rollouts become
training data (``dexmove record rollouts``, :mod:`dexmove_app.evaluation.rollouts`)."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from ..observation import Observation
from .state import PushOutcome

__all__ = ["PushRecorder"]


class PushRecorder(Protocol):
    """Receives each push segment: its contact, its 30 Hz observations and its outcome."""

    def contact(self, cloud_m: np.ndarray, contact_hand: np.ndarray) -> None:
        """A contact is about to be made: the perceived cloud (N, 3), table frame, and the contact hand pose
        (25,) = A_hand (16), R_wrist 6-D (6), T_wrist (3)."""

    def step(self, obs: Observation) -> None:
        """One observation of the push phase (before this step's command)."""

    # Optional: ``label(plan: HandPlan, forces (T_f, 4))`` - the expert's plan for the state of the last
    # ``step`` (planners that carry one, :mod:`.dagger`), the training label of that frame.

    def end(self, outcome: PushOutcome) -> None:
        """The push segment ended with ``outcome``."""

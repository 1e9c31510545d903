"""DAgger data collection (Ross et al., 2011): a learned motion policy drives, an expert labels.

Behaviour cloning of the expert's closed-loop rollouts (``dexmove record rollouts --method replan``)
trains DexMove-Policy on the states the *expert* visits; the policy's own small errors take it to states
the data never showed, and they compound. :class:`DaggerPolicy` runs the learned policy in the loop and
asks the expert (:class:`skills.dexmove.replan.ReplanPolicy`) for its plan from every state where a chunk is
planned; the plan travels with the executed chunk as :attr:`HandPlan.expert` and a recorder stores it
as the label (episode kind ``relabel``). With ``expert_share`` > 0 a random share of the chunks is
executed by the expert instead (DAgger's mixture policy, beta), which keeps early iterations from
wandering far from anything useful.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from hardware.errors import ConfigError

from .planners import HandPlan, MotionPolicy


class DaggerPolicy:
    """A :class:`~skills.dexmove.planners.MotionPolicy`: ``learner`` acts (or, with probability ``expert_share``
    per chunk, ``expert``); every returned plan carries the expert's plan for the same state."""

    def __init__(self, learner: MotionPolicy, expert: MotionPolicy, expert_share: float = 0.0, seed: int = 0):
        if not 0.0 <= expert_share <= 1.0:
            raise ConfigError(f"expert_share must be in [0, 1], got {expert_share}")
        self.learner, self.expert, self.expert_share = learner, expert, float(expert_share)
        self._rng = np.random.default_rng(seed)
        self.expert_chunks = 0
        self.learner_chunks = 0

    def set_object(self, cloud_m: np.ndarray, obj_pose: np.ndarray) -> None:
        for p in (self.learner, self.expert):
            bind = getattr(p, "set_object", None)
            if bind is not None:
                bind(cloud_m, obj_pose)

    def predict(self, history: dict[str, np.ndarray], target: np.ndarray, forces: np.ndarray,
                seed: int) -> HandPlan:
        label = self.expert.predict(history, target, forces, seed)
        if self._rng.random() < self.expert_share:
            self.expert_chunks += 1
            act = label
        else:
            self.learner_chunks += 1
            act = self.learner.predict(history, target, forces, seed)
        return replace(act, expert=label)


__all__ = ["DaggerPolicy"]

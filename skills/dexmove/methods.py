"""The DexMove skill's methods (``--method``): which planners run the skill (paper Sec. 5.1-5.2).

=====================  ===================================================================================
method                 planners
=====================  ===================================================================================
dexmove                contact policy + TaFo-Net + DexMove-Policy (paper Sec. 4)
heuristic_force        TaFo-Net replaced by the slip rule "raise the force by a fixed increment" (Sec. 5.2)
no_cross_finger        TaFo-Net trained without cross-finger attention
no_shear               TaFo-Net trained on the normal channel only
wrist_only             DexMove-Policy trained on wrist-only data; the fingers hold their contact posture
open_loop              replay of the nearest successful library trajectory, no feedback (:mod:`.open_loop`)
replan                 the learned contact and force planners, the synthesis planner re-run every chunk as
                       the motion planner (:mod:`.replan`)
replan_wrist_only      replan with the fingers locked
dagger                 DexMove-Policy drives, the replan expert labels every chunk (:mod:`.dagger`)
dagger_wrist_only      the wrist-only policy drives, replan_wrist_only labels
=====================  ===================================================================================

The networks of each come from :mod:`.networks` (the shipped checkpoints by default).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal, get_args

from hardware.errors import RegistryError

from .dagger import DaggerPolicy
from .networks import METHODS as NETWORK_METHODS
from .networks import load_library, load_planners
from .open_loop import OpenLoopReplay
from .planners import ContactPlanner, ForcePlanner, MotionPolicy
from .replan import ReplanConfig, ReplanPolicy

__all__ = ["DAGGER_METHODS", "METHOD_NAMES", "Method", "Planners", "REPLAN_METHODS", "planners_for"]

Method = Literal["dexmove", "heuristic_force", "no_cross_finger", "no_shear", "wrist_only", "open_loop", "replan",
                 "replan_wrist_only", "dagger", "dagger_wrist_only"]
METHOD_NAMES: tuple[str, ...] = get_args(Method)
REPLAN_METHODS: dict[str, bool] = {"replan": False, "replan_wrist_only": True}
"""Methods whose motion planner is :class:`~.replan.ReplanPolicy` -> whether its fingers are locked."""
DAGGER_METHODS: dict[str, str] = {"dagger": "dexmove", "dagger_wrist_only": "wrist_only"}
"""DAgger collection (:mod:`.dagger`): the method whose learned policy drives while replan labels."""


@dataclass
class Planners:
    """The three planners of a method; ``open_loop`` is set when one replay object plays all three."""

    contact: ContactPlanner
    force: ForcePlanner
    policy: MotionPolicy
    open_loop: OpenLoopReplay | None = None


def planners_for(method: str, checkpoint_dir: str | Path | None = None, policy_noise_scale: float = 1.0,
                 expert_share: float = 0.0, seed: int = 0) -> Planners:
    """The planners of ``method``; RegistryError listing the methods otherwise. ``policy_noise_scale``:
    DexMove-Policy's start noise X_0; ``expert_share``: the share of DAgger chunks the expert executes."""
    if method not in METHOD_NAMES:
        raise RegistryError(f"unknown method {method!r}; known methods: {sorted(METHOD_NAMES)}")
    if method == "open_loop":
        replay = OpenLoopReplay(load_library(checkpoint_dir))
        return Planners(replay, replay, replay, open_loop=replay)
    base = "dexmove" if method in REPLAN_METHODS else DAGGER_METHODS.get(method, method)
    if base not in NETWORK_METHODS:
        raise RegistryError(f"method {method!r} has no networks; known: {sorted(NETWORK_METHODS)}")
    contact, force, policy = load_planners(base, checkpoint_dir, policy_noise_scale=float(policy_noise_scale))
    if method in REPLAN_METHODS:
        policy = ReplanPolicy(ReplanConfig(wrist_only=REPLAN_METHODS[method]))
    elif method in DAGGER_METHODS:
        expert = ReplanPolicy(ReplanConfig(wrist_only=base == "wrist_only", markov=True))
        policy = DaggerPolicy(policy, expert, expert_share, seed=seed)
    return Planners(contact, force, policy)

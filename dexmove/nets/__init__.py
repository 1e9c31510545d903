"""The three DexMove networks (paper Sec. 4): the flow-matching contact policy, DexMove-Policy and
TaFo-Net, with the flow-matching core, the canonical object frame, normalisation, force planners and
checkpoints. Training lives in :mod:`dexmove.training`; ``docs/networks.md`` describes it all."""

from .checkpoint import build_net, load_checkpoint, save_checkpoint
from .configs import ContactConfig, PolicyConfig, TafoConfig, TrainConfig, preset
from .contact import ContactPolicy
from .flow import EMA, FlowNet, euler_integrate, reflow_pairs
from .heuristic import HeuristicForceConfig, HeuristicForcePlanner, TafoForcePlanner
from .policy import DexMovePolicy
from .tafonet import TaFoNet, force_from_field

__all__ = [
    "EMA", "ContactConfig", "ContactPolicy", "DexMovePolicy", "FlowNet", "HeuristicForceConfig",
    "HeuristicForcePlanner", "PolicyConfig", "TaFoNet", "TafoConfig", "TafoForcePlanner", "TrainConfig",
    "build_net", "euler_integrate", "force_from_field", "load_checkpoint", "preset", "reflow_pairs",
    "save_checkpoint",
]

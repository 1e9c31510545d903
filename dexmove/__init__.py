"""The DexMove stack (below the skills): the dataset and episode store (:mod:`.data`), trajectory
synthesis (:mod:`.synthesis`, paper Sec. 3.1), tactile processing (:mod:`.tactile`), the three networks
(:mod:`.nets`, Sec. 4) and their training (:mod:`.training`), perception (:mod:`.perception`), demonstration
recording (:mod:`.recording`), the hand's kinematic and collision model (:mod:`.hand_model`) and the
shipped checkpoints (``checkpoints/``). It imports :mod:`hardware` only; the application shell is
:mod:`dexmove_app`."""

from pathlib import Path

__version__ = "0.1.0"

SHIPPED_CHECKPOINTS = Path(__file__).resolve().parent / "checkpoints"
"""The checkpoints shipped in the package: one sub-directory per network (safetensors + JSON)."""

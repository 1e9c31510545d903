"""Training of the three networks: the shared loop (EMA, validation, checkpoints, resume, ReFlow) and
the DDP plumbing for ``torchrun``."""

from .ddp import DistContext, setup, teardown
from .loop import fit_normalizer, train
from .specs import dataset_fingerprint, window_spec

__all__ = ["DistContext", "dataset_fingerprint", "fit_normalizer", "setup", "teardown", "train", "window_spec"]

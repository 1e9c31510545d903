"""The DexMove networks as the skill's planners: which checkpoints each learned method loads
(:data:`METHODS`; the whole method table is :mod:`.methods`) and the wrappers that make them planners.

Checkpoints are read from a directory holding one sub-directory per network (``contact``, ``tafonet``,
``policy``, the ablations' ``tafonet_no_cross_finger``, ``tafonet_no_shear``, ``policy_wrist_only``, and
the open-loop baseline's trajectory ``library``),
each as written by ``dexmove train`` (safetensors + JSON, never pickle). The default directory is the
checkpoints shipped in the package (``dexmove/checkpoints``), overridable with ``$DEXMOVE_CHECKPOINTS``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from dexmove import SHIPPED_CHECKPOINTS
from dexmove.data.library import TrajectoryLibrary
from dexmove.errors import CheckpointsAbsent
from hardware.errors import ConfigError, RegistryError
from hardware.geometry import mat_to_rot6d, rot6d_to_mat

from .planners import HandPlan

POLICY_STEPS = 10
"""Euler steps of DexMove-Policy's sampler at run time (ReFlow-distilled)."""


@dataclass(frozen=True)
class NetworkSet:
    """The checkpoint sub-directories a learned method loads (``heuristic``: the slip rule, no network)."""

    contact: str
    force: str
    policy: str
    doc: str


METHODS: dict[str, NetworkSet] = {
    "dexmove": NetworkSet("contact", "tafonet", "policy", "contact policy + TaFo-Net + DexMove-Policy"),
    "heuristic_force": NetworkSet("contact", "heuristic", "policy", "slip rule instead of TaFo-Net"),
    "no_cross_finger": NetworkSet("contact", "tafonet_no_cross_finger", "policy",
                                  "TaFo-Net without cross-finger attention"),
    "no_shear": NetworkSet("contact", "tafonet_no_shear", "policy", "TaFo-Net on the normal channel only"),
    "wrist_only": NetworkSet("contact", "tafonet", "policy_wrist_only", "wrist-only policy, fingers locked"),
}


def default_checkpoint_dir() -> Path:
    env = os.environ.get("DEXMOVE_CHECKPOINTS")
    if env:
        return Path(env)
    return SHIPPED_CHECKPOINTS


def inference_threads() -> int:
    """torch CPU threads for the 30 Hz loop: ``$DEXMOVE_TORCH_THREADS``, default 1. The networks are small;
    a second thread mostly waits for a core on a busy machine (``dexmove bench latency``: 7 ms median per
    chunk with 1 thread against 100 ms with 2 at load 6)."""
    try:
        return max(1, int(os.environ.get("DEXMOVE_TORCH_THREADS", "1")))
    except ValueError:
        raise ConfigError(f"DEXMOVE_TORCH_THREADS must be an integer, got {os.environ['DEXMOVE_TORCH_THREADS']!r}") from None


def _load(root: Path, name: str, network: str):
    import torch  # lazy: torch loads only with a network

    torch.set_num_threads(inference_threads())
    path = root / name
    if not path.exists():
        have = sorted(p.name for p in root.iterdir() if p.is_dir()) if root.exists() else []
        raise ConfigError(f"checkpoint {name!r} not found in {root} (have: {have}); train it with "
                          f"`dexmove train {network} --out {path}` or set DEXMOVE_CHECKPOINTS")
    weights = path / "weights.safetensors"
    stamp = weights.stat().st_mtime_ns if weights.exists() else 0
    return _load_cached(str(path.resolve()), network, stamp)


@lru_cache(maxsize=16)
def _load_cached(path: str, network: str, stamp: int):
    """One network per (checkpoint, file version) and process: a skill is made per trial, and re-loading
    re-traces the TorchScript inference paths, whose compiled code torch keeps for the process's life
    (about 40 MB per evaluation trial before this cache). The networks are only read at inference."""
    from dexmove.nets import load_checkpoint  # lazy: torch loads only with a network

    model, _meta = load_checkpoint(Path(path), network)
    return model.eval()


class NetContactPlanner:
    """The flow-matching contact policy (Sec. 4.1)."""

    def __init__(self, net):
        self.net = net

    def propose(self, cloud_m, obj_pose, target, k, seed):
        out = self.net.predict(np.asarray(cloud_m, np.float32), np.asarray(obj_pose, np.float32),
                               np.asarray(target, np.float32), num_samples=int(k), seed=int(seed))
        return np.asarray(out)[0]


class NetForcePlanner:
    """TaFo-Net (or the heuristic rule) planning G_{1:T_f} from the history."""

    def __init__(self, planner):
        self.planner = planner

    def reset(self) -> None:
        pass

    def plan(self, history, target):
        g = self.planner.plan(history["tactile"], history["obj_pose"], np.asarray(target, np.float32),
                              history["force"], history["in_contact"])
        return np.asarray(g, dtype=np.float32).reshape(-1, 4) if np.asarray(g).ndim == 2 else np.asarray(g)[0]


class NetMotionPolicy:
    """DexMove-Policy (Sec. 4.2) with the ReFlow-distilled 10-step sampler."""

    def __init__(self, net, lock_fingers: bool = False, steps: int = POLICY_STEPS, noise_scale: float = 1.0):
        self.net = net
        self.lock_fingers = lock_fingers
        self.steps = steps
        self.noise_scale = noise_scale

    def predict(self, history, target, forces, seed):
        out = self.net.predict(history, np.asarray(target, np.float32), np.asarray(forces, np.float32),
                               steps=self.steps, seed=int(seed), noise_scale=self.noise_scale)
        a_hand = np.asarray(out["a_hand"])[0].astype(float)
        wrist_pos = np.asarray(out["wrist_pos"])[0].astype(float)
        wrist_r6 = np.asarray(out["wrist_rot6d"])[0].astype(float)
        if getattr(self.net.cfg, "future_source", "measured") == "plan" and "a_hand_plan" in history:
            a_hand, wrist_pos, wrist_r6 = _onto_command(history, a_hand, wrist_pos, wrist_r6)
        if self.lock_fingers:
            a_hand = np.repeat(np.asarray(history["a_hand_plan"] if "a_hand_plan" in history else history["a_hand"],
                                          dtype=float)[-1:], a_hand.shape[0], axis=0)
        return HandPlan(a_hand=a_hand, wrist_pos=wrist_pos, wrist_rot6d=wrist_r6)


def _onto_command(history, a_hand, wrist_pos, wrist_r6):
    """A policy trained on plan increments (``future_source="plan"``) decodes them onto the *measured*
    current state; move them onto the current *command*: x_cmd(t+k) = cmd(t) + (x(t+k) - meas(t)), and
    R_cmd(t+k) = R_cmd(t) R_meas(t)^T R(t+k)."""
    a_meas, a_cmd = np.asarray(history["a_hand"], float)[-1], np.asarray(history["a_hand_plan"], float)[-1]
    p_meas, p_cmd = np.asarray(history["wrist_pos"], float)[-1], np.asarray(history["wrist_pos_plan"], float)[-1]
    r_meas = rot6d_to_mat(np.asarray(history["wrist_rot6d"], float)[-1])
    r_cmd = rot6d_to_mat(np.asarray(history["wrist_rot6d_plan"], float)[-1])
    lead = r_cmd @ r_meas.T
    rots = np.stack([mat_to_rot6d(lead @ rot6d_to_mat(r)) for r in wrist_r6])
    return a_cmd + (a_hand - a_meas), p_cmd + (wrist_pos - p_meas), rots


def load_library(checkpoint_dir: str | Path | None = None):
    """The open-loop baseline's trajectory library (``library`` in the checkpoint directory)."""
    root = Path(checkpoint_dir) if checkpoint_dir else default_checkpoint_dir()
    return TrajectoryLibrary.load(root / "library")


def _check_installed(root: Path, method: str, spec: NetworkSet) -> None:
    """CheckpointsAbsent when none of ``method``'s checkpoints is installed (a skill needing none may stand
    in); a ConfigError naming them when only some are (a damaged install never falls back)."""
    wanted = [n for n in (spec.contact, spec.force, spec.policy) if n != "heuristic"]
    missing = [n for n in wanted if not (root / n).exists()]
    if not missing:
        return
    hint = f"train them with `dexmove train` or set DEXMOVE_CHECKPOINTS (see {SHIPPED_CHECKPOINTS / 'README.md'})"
    if len(missing) == len(wanted):
        raise CheckpointsAbsent(f"the {method} checkpoints ({', '.join(wanted)}) are not installed in {root}; {hint}")
    raise ConfigError(f"checkpoint(s) {missing} of {method} missing from {root} (the others are there: a damaged "
                      f"install); {hint}")


def load_planners(method: str = "dexmove", checkpoint_dir: str | Path | None = None,
                  policy_noise_scale: float = 1.0):
    """(contact, force, policy) planners of ``method``; RegistryError listing the methods otherwise.
    ``policy_noise_scale``: DexMove-Policy's start noise X_0 (1 samples as trained, 0 starts every chunk
    at the mean)."""
    if method not in METHODS:
        raise RegistryError(f"unknown method {method!r}; known methods: {sorted(METHODS)}")
    spec = METHODS[method]
    root = Path(checkpoint_dir) if checkpoint_dir else default_checkpoint_dir()
    _check_installed(root, method, spec)
    contact = NetContactPlanner(_load(root, spec.contact, "contact"))
    if spec.force == "heuristic":
        from dexmove.nets import HeuristicForcePlanner  # lazy: torch loads only with a network

        force = NetForcePlanner(HeuristicForcePlanner())
    else:
        from dexmove.nets import TafoForcePlanner  # lazy: torch loads only with a network

        force = NetForcePlanner(TafoForcePlanner(_load(root, spec.force, "tafonet")))
    policy = NetMotionPolicy(_load(root, spec.policy, "policy"), lock_fingers=method == "wrist_only",
                             noise_scale=policy_noise_scale)
    return contact, force, policy

"""Checkpoints: safetensors weights + a JSON description; loading never unpickles.

A checkpoint is a directory::

    DIR/
      weights.safetensors     inference weights (the EMA copy), normalisation statistics included
      checkpoint.json         format, network, config, dataset fingerprint, training progress, and the
                              SHA-256 of weights.safetensors
      train_state.safetensors raw weights and optimiser tensors (only for --resume)
      train_state.json        step, optimiser hyper-parameters, EMA counter, validation history

``checkpoint.json`` is written last (atomically), so a checkpoint exists once its JSON exists, and the
hash catches a weights file that was truncated or replaced. A checkpoint for another network, another
architecture or with a corrupt file raises :class:`~hardware.errors.ConfigError` naming the file.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file
from torch import nn

from hardware.errors import ConfigError, RegistryError

from .configs import NET_NAMES, NetConfig, config_from_dict, config_to_dict, validate_net_config
from .contact import ContactPolicy
from .policy import DexMovePolicy
from .tafonet import TaFoNet

FORMAT = "dexmove-checkpoint"
VERSION = 1
WEIGHTS, META, TRAIN_WEIGHTS, TRAIN_META = ("weights.safetensors", "checkpoint.json", "train_state.safetensors",
                                            "train_state.json")
NETWORKS: dict[str, type[nn.Module]] = {"contact": ContactPolicy, "tafonet": TaFoNet, "policy": DexMovePolicy}


def build_net(network: str, cfg: NetConfig) -> nn.Module:
    """A fresh network of kind ``network`` (``contact``, ``tafonet`` or ``policy``)."""
    if network not in NETWORKS:
        raise RegistryError(f"unknown network {network!r}; known: {list(NET_NAMES)}")
    return NETWORKS[network](cfg)


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _atomic_json(path: Path, data: dict) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=True))
    os.replace(tmp, path)


def _atomic_tensors(path: Path, tensors: dict[str, torch.Tensor], metadata: dict[str, str] | None = None) -> None:
    tmp = path.with_suffix(".tmp")
    save_file({k: v.detach().contiguous().cpu() for k, v in tensors.items()}, str(tmp), metadata=metadata)
    os.replace(tmp, path)


def save_checkpoint(path: str | Path, network: str, model: nn.Module, cfg: NetConfig,
                    dataset: dict[str, Any] | None = None, progress: dict[str, Any] | None = None) -> Path:
    """Write ``model``'s weights (pass the EMA copy) and description to the directory ``path``."""
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    _atomic_tensors(path / WEIGHTS, dict(model.state_dict()), {"format": FORMAT, "network": network})
    _atomic_json(path / META, {"format": FORMAT, "version": VERSION, "network": network,
                               "config": config_to_dict(cfg), "dataset": dataset or {}, "progress": progress or {},
                               "weights_sha256": _sha256(path / WEIGHTS)})
    return path


def read_meta(path: str | Path) -> dict[str, Any]:
    """The parsed ``checkpoint.json`` of ``path``, checked for format and version."""
    path = Path(path)
    meta_path = path / META
    if not meta_path.is_file():
        raise ConfigError(f"{path}: not a DexMove checkpoint (no {META}); train one with `dexmove train`")
    try:
        meta = json.loads(meta_path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ConfigError(f"{meta_path}: corrupt checkpoint description: {e}") from e
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise ConfigError(f"{meta_path}: format is {meta.get('format') if isinstance(meta, dict) else meta!r}, "
                          f"expected {FORMAT!r}")
    if meta.get("version") != VERSION:
        raise ConfigError(f"{meta_path}: checkpoint version {meta.get('version')}, this DexMove reads {VERSION}")
    return meta


def load_checkpoint(path: str | Path, network: str | None = None) -> tuple[nn.Module, dict[str, Any]]:
    """The network stored in ``path`` (in eval mode) and its description. With ``network`` given, a
    checkpoint of another network is a ConfigError."""
    path = Path(path)
    meta = read_meta(path)
    have = meta.get("network")
    if have not in NETWORKS:
        raise ConfigError(f"{path / META}: unknown network {have!r}; known: {list(NET_NAMES)}")
    if network is not None and have != network:
        raise ConfigError(f"{path}: holds a {have!r} network, expected {network!r}")
    cfg = config_from_dict(have, meta.get("config", {}), where=f"{path / META}: config")
    validate_net_config(cfg, where=f"{path / META}: config")  # before anything is allocated
    model = build_net(have, cfg)
    load_weights(model, path / WEIGHTS, meta.get("weights_sha256"))
    return model.eval(), meta


def load_weights(model: nn.Module, file: Path, sha256: str | None = None) -> None:
    """Load safetensors ``file`` into ``model`` strictly; every problem is a ConfigError naming the file."""
    if not file.is_file():
        raise ConfigError(f"{file}: weights file missing")
    if sha256 is not None and _sha256(file) != sha256:
        raise ConfigError(f"{file}: contents do not match the SHA-256 recorded in {META} (corrupt or replaced); "
                          f"re-copy or retrain the checkpoint")
    try:
        tensors = load_file(str(file))
    except (SafetensorError, OSError, ValueError) as e:
        raise ConfigError(f"{file}: corrupt weights file: {e}") from e
    bad = sorted(k for k, t in tensors.items() if t.is_floating_point() and not bool(torch.isfinite(t).all()))
    if bad:
        raise ConfigError(f"{file}: tensor(s) {bad[:5]}{' ...' if len(bad) > 5 else ''} hold NaN or inf; "
                          "re-copy or retrain the checkpoint")
    want = model.state_dict()
    missing = sorted(set(want) - set(tensors))
    unexpected = sorted(set(tensors) - set(want))
    shapes = [f"{k}: file {tuple(tensors[k].shape)} vs model {tuple(want[k].shape)}"
              for k in want if k in tensors and tensors[k].shape != want[k].shape]
    if missing or unexpected or shapes:
        parts = []
        if missing:
            parts.append(f"missing {missing[:5]}{' ...' if len(missing) > 5 else ''}")
        if unexpected:
            parts.append(f"unexpected {unexpected[:5]}{' ...' if len(unexpected) > 5 else ''}")
        if shapes:
            parts.append(f"shape mismatch {shapes[:3]}")
        raise ConfigError(f"{file}: weights do not fit the configured network: {'; '.join(parts)}")
    model.load_state_dict(tensors, strict=True)


# ---------------------------------------------------------------------- resumable training state
def save_train_state(path: str | Path, model: nn.Module, optimizer: torch.optim.Optimizer,
                     state: dict[str, Any]) -> None:
    """Raw weights, optimiser tensors (flattened) and ``state`` (JSON) for ``--resume``."""
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    tensors = {f"model.{k}": v for k, v in model.state_dict().items()}
    opt = optimizer.state_dict()
    for idx, st in opt["state"].items():
        for key, val in st.items():
            tensors[f"optim.{idx}.{key}"] = val if isinstance(val, torch.Tensor) else torch.tensor(val)
    _atomic_tensors(path / TRAIN_WEIGHTS, tensors)
    _atomic_json(path / TRAIN_META, {**state, "param_groups": opt["param_groups"],
                                     "sha256": _sha256(path / TRAIN_WEIGHTS)})


def load_train_state(path: str | Path, model: nn.Module, optimizer: torch.optim.Optimizer) -> dict[str, Any]:
    """Restore what :func:`save_train_state` wrote; returns its JSON state."""
    path = Path(path)
    meta_path = path / TRAIN_META
    if not meta_path.is_file():
        raise ConfigError(f"{path}: nothing to resume (no {TRAIN_META}); start without --resume")
    try:
        state = json.loads(meta_path.read_text())
    except json.JSONDecodeError as e:
        raise ConfigError(f"{meta_path}: corrupt training state: {e}") from e
    file = path / TRAIN_WEIGHTS
    if not file.is_file() or _sha256(file) != state.get("sha256"):
        raise ConfigError(f"{file}: missing or does not match {TRAIN_META}; cannot resume")
    tensors = load_file(str(file))
    model_t = {k[len("model."):]: v for k, v in tensors.items() if k.startswith("model.")}
    want = model.state_dict()
    if set(model_t) != set(want) or any(model_t[k].shape != want[k].shape for k in want):
        raise ConfigError(f"{file}: the saved model does not match the configured network; resume with the "
                          f"same --config or choose another --out")
    model.load_state_dict(model_t)
    opt_state: dict[int, dict[str, torch.Tensor]] = {}
    for k, v in tensors.items():
        if k.startswith("optim."):
            _, idx, key = k.split(".", 2)
            opt_state.setdefault(int(idx), {})[key] = v
    optimizer.load_state_dict({"state": opt_state, "param_groups": state["param_groups"]})
    return state

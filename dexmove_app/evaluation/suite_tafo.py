"""Table 4's force-prediction error, offline: TaFo-Net on noisy tactile histories against the clean future.

Paper Sec. 5.4 adds Gaussian noise N(0, sigma^2) to every channel of the normalised tactile field V and
measures TaFo-Net's force-prediction error. Here, for each held-out window of the given episode stores
whose object is the book or the large can (the object name in the episode's metadata):

* the T_p history fields get the simulator's noise model (``hardware.sim.tactile_model``): V + N(0,
  sigma^2) per channel, clipped to the channel ranges (shear direction [-1, 1], shear magnitude and
  normal [0, 1]); the noise is drawn from ``default_rng([seed, round(1000 sigma), episode, frame])``
  so every sigma sees the same windows and the same noise pattern, scaled;
* TaFo-Net predicts the next T_f fields and their forces G (:func:`dexmove.nets.force_from_field`);
* the target is the force of the *clean* future fields, G(V_{t+1..t+T_f}).

``force_mse`` is the mean over windows, T_f frames and 4 fingers of ((G_pred - G_clean) / 3 mm)^2:
G in units of the normal channel's full scale (``TactileScales.depth_scale_m``), so 1.0 is an error of
the whole range, like the paper's normalised field. ``field_mse`` is the mean squared error of the
predicted fields themselves. Held-out windows are those of the validation split that training uses
(the last 10 % of each store's episodes, :class:`~dexmove.data.windows.WindowReader`); future
frames past the end of an episode are left out.

Without a checkpoint or a dataset, or with no held-out windows of an object, the result says why
instead of giving numbers.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from dexmove.data.store import EpisodeStore
from hardware.errors import DexMoveError
from hardware.tactile_layout import TactileScales

__all__ = ["add_field_noise", "episode_object", "heldout_episodes", "tafo_noise_mse"]

VAL_FRACTION = 0.1
"""As :class:`~dexmove.data.windows.WindowReader`'s default: the held-out split."""


def add_field_noise(v: np.ndarray, sigma: float, rng: np.random.Generator) -> np.ndarray:
    """``v`` (..., 33, 4) plus N(0, sigma^2) per channel, clipped as the simulated sensor clips it."""
    if sigma <= 0:
        return np.asarray(v, dtype=np.float32)
    out = np.asarray(v, dtype=np.float64) + rng.normal(0.0, sigma, np.shape(v))
    out[..., :2] = np.clip(out[..., :2], -1.0, 1.0)
    out[..., 2:] = np.clip(out[..., 2:], 0.0, 1.0)
    return out.astype(np.float32)


def episode_object(meta: dict[str, Any]) -> str | None:
    """The object name of an episode: synthesis stores ``{"object": {"name": ...}}``, demonstrations
    ``{"object": "name"}``."""
    obj = meta.get("object")
    if isinstance(obj, dict):
        obj = obj.get("name")
    return str(obj).lower() if obj is not None else None


def heldout_episodes(metas: list[dict[str, Any]], val_fraction: float = VAL_FRACTION) -> list[int]:
    """Indices of the validation split, as the window reader selects it (episodes of >= 2 frames)."""
    sel = [i for i, m in enumerate(metas) if int(m.get("num_frames", 2)) >= 2]
    n_val = 0 if len(sel) < 2 or val_fraction <= 0 else max(1, int(math.ceil(val_fraction * len(sel))))
    return sel[len(sel) - n_val:]


def _windows(tactile: np.ndarray, obj_pose: np.ndarray, t_p: int, t_f: int, starts: np.ndarray):
    """History fields (N, T_p, 4, 33, 4), poses (N, T_p, 3), masks (N, T_p), clean futures (N, T_f, 4, 33, 4)."""
    hist = starts[:, None] - t_p + 1 + np.arange(t_p)
    fut = starts[:, None] + 1 + np.arange(t_f)
    mask = hist >= 0
    hist = np.maximum(hist, 0)
    return tactile[hist], obj_pose[hist], mask, tactile[fut]


def tafo_noise_mse(checkpoint: str | Path | None, datasets: Sequence[str | Path], objects: Sequence[str],
                   sigmas: Sequence[float], seed: int = 0, max_windows: int = 512,
                   batch_size: int = 64) -> dict[str, Any]:
    """``{"available", "reason", "checkpoint", "datasets", "per_object": {obj: {"windows", "episodes",
    "rows": [{"sigma", "force_mse", "field_mse"}]}}}`` (see the module docstring)."""
    out: dict[str, Any] = {"available": False, "reason": None, "checkpoint": None if checkpoint is None else str(checkpoint),
                           "datasets": [str(d) for d in datasets], "per_object": {}}
    if checkpoint is None:
        out["reason"] = "no TaFo-Net checkpoint given (--tafonet DIR)"
        return out
    if not datasets:
        out["reason"] = "no dataset given for held-out windows (--dataset STORE)"
        return out
    try:
        import torch  # lazy: torch loads only with a network

        from dexmove.nets import load_checkpoint  # lazy: torch loads only with a network
        from dexmove.nets.tafonet import force_from_field  # lazy: torch loads only with a network

        net, _ = load_checkpoint(checkpoint, "tafonet")
        stores = [EpisodeStore.open(d) for d in datasets]
    except DexMoveError as e:
        out["reason"] = f"cannot load: {e}"
        return out
    t_p, t_f = net.cfg.t_p, net.cfg.t_f
    depth_scale = TactileScales().depth_scale_m
    torch.manual_seed(seed)
    for name in objects:
        key = name.lower()
        samples = []  # (store index, episode, frame)
        for si, store in enumerate(stores):
            metas = store.metas
            for e in heldout_episodes(metas):
                if episode_object(metas[e]) != key:
                    continue
                n = int(metas[e].get("num_frames", 0))
                samples += [(si, e, t) for t in range(n - t_f)]  # whole future inside the episode
        entry: dict[str, Any] = {"windows": 0, "episodes": len({(s, e) for s, e, _ in samples}), "rows": []}
        out["per_object"][name] = entry
        if not samples:
            entry["reason"] = f"no held-out windows of {name!r} (need episodes longer than T_f = {t_f} frames)"
            continue
        rng = np.random.default_rng([seed, 77])
        if len(samples) > max_windows:
            samples = [samples[i] for i in sorted(rng.choice(len(samples), max_windows, replace=False))]
        entry["windows"] = len(samples)
        data = {}
        for si, e in {(s, e) for s, e, _ in samples}:
            ep = stores[si].episode(e, ("tactile", "obj_pose", "target"))
            data[si, e] = (ep["tactile"].astype(np.float32), ep["obj_pose"].astype(np.float32),
                           ep["target"].astype(np.float32))
        for sigma in sigmas:
            sq_force, sq_field, count = 0.0, 0.0, 0
            for b0 in range(0, len(samples), batch_size):
                batch = samples[b0:b0 + batch_size]
                hv, hp, hm, fv, tg = [], [], [], [], []
                for si, e, t in batch:
                    tac, pose, target = data[si, e]
                    h, p, m, f = _windows(tac, pose, t_p, t_f, np.array([t]))
                    noise_rng = np.random.default_rng([seed, int(round(1000 * sigma)), si, e, t])
                    hv.append(add_field_noise(h[0], sigma, noise_rng))
                    hp.append(p[0])
                    hm.append(m[0])
                    fv.append(f[0])
                    tg.append(target)
                pred = net.predict(np.stack(hv), np.stack(hp), np.stack(tg), np.stack(hm).astype(np.float32),
                                   trace=False)
                clean = np.stack(fv)
                g_clean = force_from_field(torch.as_tensor(clean)).numpy()
                sq_force += float((((pred["force"] - g_clean) / depth_scale) ** 2).sum())
                sq_field += float(((pred["tactile"] - clean) ** 2).mean(axis=(-1, -2)).sum())
                count += pred["force"].size
            entry["rows"].append({"sigma": float(sigma), "force_mse": round(sq_force / count, 6),
                                  "field_mse": round(sq_field / count, 6)})
    out["available"] = any(e["rows"] for e in out["per_object"].values())
    if not out["available"]:
        out["reason"] = "no held-out windows of " + ", ".join(repr(o) for o in objects) + " in the datasets"
    return out

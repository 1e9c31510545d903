"""``dexmove bench latency``: time one action chunk (TaFo-Net + DexMove-Policy with the 10-step sampler)
and one contact-policy inference, batch 1, for the **shipped checkpoints** (``shipped``: what the skill runs,
:data:`dexmove.SHIPPED_CHECKPOINTS`) and, beside them, the ``small`` and ``paper`` configs.

The optimised path is the inference API (``predict`` under ``torch.inference_mode``, the encoder memory
and its cross-attention keys/values computed once per chunk). The reference is a plain eager
implementation of the same networks and weights: autograd's ``no_grad`` only, and the full network
(encoder and decoder) evaluated at every ODE step, as ``model(x_t, t, condition)`` would be.
Untrained (randomly initialised) weights time the same as trained ones.

**Time budget.** The paper config is slow on a small CPU (a quarter of a second a chunk on a loaded 2-core
machine, half a second a contact inference), so every measurement stops at ``repeats`` samples or at its
share of ``budget_s`` (:data:`SHARES`), whichever comes first, after at least :data:`MIN_SAMPLES`; the first
call of the traced path (TorchScript tracing, several seconds) and its first optimised runs (:data:`TRACED_WARMUP`) count against
the budget. Each figure comes
with the number of samples behind it (``samples``).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import torch

from .checkpoint import build_net, load_checkpoint
from .configs import preset
from .features import POLICY_ARRAYS
from .flow import euler_integrate
from .policy import DexMovePolicy
from .tafonet import TaFoNet, force_from_field

logger = logging.getLogger(__name__)

SHARES = {"chunk": 0.55, "untraced": 0.08, "eager": 0.12, "tafonet": 0.08, "contact": 0.17}
"""Each measurement's share of a preset's time budget."""
MIN_SAMPLES = 3
"""Samples a measurement takes however long they take."""
TRACED_WARMUP = 5
"""Warm-up calls of a traced path however long they take: the first traces, the next few are optimised."""
Progress = Callable[[str, str], None]
"""``progress(preset, measurement)`` before each measurement starts."""


def _inputs(t_p: int, t_f: int, rng: np.random.Generator) -> dict[str, Any]:
    hist = {
        "p_hand": rng.normal(0, 0.05, (t_p, 16, 3)), "a_hand": rng.uniform(0, 1, (t_p, 16)),
        "wrist_rot6d": np.tile([1.0, 0, 0, 0, 1, 0], (t_p, 1)), "wrist_pos": rng.normal(0, 0.05, (t_p, 3)) + [0, 0, 0.1],
        "obj_pose": rng.normal(0, 0.05, (t_p, 3)), "contact_pos": rng.normal(0, 0.005, (t_p, 4, 3)),
        "force": rng.uniform(0, 0.002, (t_p, 4)), "in_contact": np.ones((t_p, 4), bool),
    }
    return {"hist": {k: hist[k] for k in POLICY_ARRAYS}, "tactile": rng.uniform(0, 1, (t_p, 4, 33, 4)),
            "target": np.array([0.1, 0.05, 0.3]), "cloud": rng.normal(0, 0.04, (1024, 3))}


def _timed(fn, repeats: int, warmup: int, deadline_s: float = float("inf"), min_warmup: int = 1) -> np.ndarray:
    """Latencies (ms) of up to ``repeats`` calls after ``warmup`` untimed ones, stopping at the
    ``time.perf_counter()`` deadline once :data:`MIN_SAMPLES` were taken; the warm-up stops at the deadline
    too once ``min_warmup`` calls were made (TorchScript optimises a traced graph over its first few runs)."""
    for k in range(warmup):
        fn()
        if k + 1 >= min_warmup and time.perf_counter() >= deadline_s:
            break
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append((time.perf_counter() - t0) * 1e3)
        if len(out) >= MIN_SAMPLES and time.perf_counter() >= deadline_s:
            break
    return np.asarray(out)


def chunk_fast(tafo: TaFoNet, policy: DexMovePolicy, x: dict[str, Any], steps: int,
               trace: bool = True) -> dict[str, np.ndarray]:
    """One action chunk through the inference API."""
    g = tafo.predict(x["tactile"], x["hist"]["obj_pose"], x["target"], trace=trace)["force"]
    return policy.predict(x["hist"], x["target"], g[0], steps=steps, seed=0, trace=trace)


def chunk_eager(tafo: TaFoNet, policy: DexMovePolicy, x: dict[str, Any], steps: int) -> torch.Tensor:
    """The same chunk, plainly: no inference mode, the whole policy network at every ODE step."""
    with torch.no_grad():
        v = torch.as_tensor(x["tactile"], dtype=torch.float32)[None]
        obj = torch.as_tensor(x["hist"]["obj_pose"], dtype=torch.float32)[None]
        tgt = torch.as_tensor(x["target"], dtype=torch.float32)[None]
        pred, _ = tafo(tafo.condition(v, obj, tgt, torch.ones(1, v.shape[1])))
        g = force_from_field(tafo.decode(pred)["tactile"])
        cond, cur, frame = policy.condition(x["hist"], x["target"], g[0])
        x0 = torch.randn((1, *policy.sample_shape), generator=torch.Generator().manual_seed(0))
        return euler_integrate(lambda xt, t: policy(xt, t, cond), x0, steps)


SHIPPED = "shipped"
"""The name under which the shipped checkpoints are timed (beside the presets)."""


def _networks(name: str) -> tuple[TaFoNet, DexMovePolicy, Any]:
    """(TaFo-Net, DexMove-Policy, contact policy) of a preset (untrained) or, for :data:`SHIPPED`, as
    shipped (safetensors + JSON config, no pickle)."""
    if name == SHIPPED:
        from dexmove import SHIPPED_CHECKPOINTS  # the package root: no import cycle at module load

        return tuple(load_checkpoint(SHIPPED_CHECKPOINTS / n, n)[0].eval() for n in ("tafonet", "policy", "contact"))
    return tuple(build_net(n, preset(n, name)).eval() for n in ("tafonet", "policy", "contact"))


def _bench_preset(name: str, repeats: int, warmup: int, seed: int, budget_s: float = float("inf"),
                  progress: Progress | None = None) -> dict[str, Any]:
    tafo, policy, contact = _networks(name)
    steps = policy.cfg.sample_steps
    x = _inputs(policy.cfg.t_p, policy.cfg.t_f, np.random.default_rng(seed))
    n_ref = max(20, repeats // 4)
    start = time.perf_counter()
    used = 0.0

    def timed(key: str, fn, n: int, w: int, min_warmup: int = 1) -> np.ndarray:
        nonlocal used
        if progress is not None:
            progress(name, key)
        used += SHARES[key]
        # cumulative deadlines: a measurement may use what the ones before it left over, not what the ones
        # after it need
        out = _timed(fn, n, w, start + used * budget_s, min(w, min_warmup))
        logger.debug("%s %s: %d samples, median %.2f ms", name, key, len(out), float(np.median(out)))
        return out

    fast = timed("chunk", lambda: chunk_fast(tafo, policy, x, steps), repeats, warmup, TRACED_WARMUP)
    untraced = timed("untraced", lambda: chunk_fast(tafo, policy, x, steps, trace=False), n_ref, warmup // 2)
    eager = timed("eager", lambda: chunk_eager(tafo, policy, x, steps), n_ref, warmup // 2)
    tafo_ms = timed("tafonet", lambda: tafo.predict(x["tactile"], x["hist"]["obj_pose"], x["target"]),
                    repeats // 2, warmup, TRACED_WARMUP)
    cont = timed("contact", lambda: contact.predict(x["cloud"], x["hist"]["obj_pose"][-1], x["target"], seed=0),
                 max(10, repeats // 10), 3)
    return {
        "chunk_ms_median": float(np.median(fast)), "chunk_ms_p99": float(np.percentile(fast, 99)),
        "tafonet_ms_median": float(np.median(tafo_ms)),
        "eager_chunk_ms_median": float(np.median(eager)),
        "untraced_chunk_ms_median": float(np.median(untraced)),
        "speedup_vs_eager": float(np.median(eager) / np.median(fast)),
        "contact_ms_median": float(np.median(cont)), "sample_steps": steps,
        "samples": {"chunk": len(fast), "untraced": len(untraced), "eager": len(eager), "tafonet": len(tafo_ms),
                    "contact": len(cont)},
        "seconds": round(time.perf_counter() - start, 2),
        "params": {"tafonet": sum(p.numel() for p in tafo.parameters()),
                   "policy": sum(p.numel() for p in policy.parameters()),
                   "contact": sum(p.numel() for p in contact.parameters())},
    }


def bench_latency(presets: tuple[str, ...] = (SHIPPED, "small", "paper"), repeats: int = 200, warmup: int = 20,
                  threads: int = 1, seed: int = 0, budget_s: float = float("inf"),
                  progress: Progress | None = None) -> dict[str, Any]:
    """Median and p99 chunk latency (ms), contact latency and the speed-up over the eager reference per
    preset (:data:`SHIPPED`: the shipped checkpoints); the shipped figures (else the first preset's) are
    repeated at the top level, with ``timed`` naming them. ``budget_s`` (wall seconds for all presets,
    shared equally) bounds the run (see the module docstring)."""
    torch.set_num_threads(threads)
    torch.manual_seed(seed)
    res: dict[str, Any] = {"threads": torch.get_num_threads(), "batch": 1, "budget_s": budget_s, "configs": {}}
    for name in presets:
        res["configs"][name] = _bench_preset(name, repeats, warmup, seed, budget_s / max(1, len(presets)), progress)
    top = SHIPPED if SHIPPED in res["configs"] else (presets[0] if presets else None)
    if top is not None:
        res["timed"] = top
        for k in ("chunk_ms_median", "chunk_ms_p99", "contact_ms_median"):
            res[k] = res["configs"][top][k]
    return res


__all__ = ["SHIPPED", "bench_latency", "chunk_eager", "chunk_fast"]

"""``dexmove bench eval``: evaluation throughput - wall seconds per trial and simulated-to-wall ratio."""

from __future__ import annotations

import time
from typing import Any

from .backend import SkillBackend
from .runner import EvalConfig, run_eval

__all__ = ["bench_eval"]


def bench_eval(backend: SkillBackend, method: str = "single_contact_push", trials: int = 2,
               workers: tuple[int, ...] = (1, 2), seed: int = 0, objects: tuple[str, ...] | None = None) -> dict[str, Any]:
    """Run the same trials with each worker count; seconds per trial, trials per minute, speed-up.

    Issue 10's target: the suite at ``--trials 3`` within 10 minutes on a 2-core machine, 2 workers."""
    out: dict[str, Any] = {"method": method, "trials_per_object": trials, "runs": []}
    base = None
    for w in workers:
        cfg = EvalConfig(method=method, trials=trials, seed=seed, objects=objects)
        t0 = time.perf_counter()
        report = run_eval(cfg, backend, workers=w)
        wall = time.perf_counter() - t0
        n = report["n"]
        sim = sum(t["sim_time_s"] for t in report["trials"])
        base = base or wall
        out["runs"].append({"workers": w, "trials": n, "wall_s": round(wall, 2), "s_per_trial": round(wall / n, 3),
                            "trials_per_min": round(60 * n / wall, 2), "sim_s_per_wall_s": round(sim / wall, 2),
                            "speedup": round(base / wall, 2), "success_rate": report["success_rate"]})
    return out

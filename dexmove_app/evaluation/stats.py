"""Aggregate trial results: success rates with Wilson confidence intervals and mean times."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

__all__ = ["summarize", "wilson_interval"]


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval (lower, upper) of a binomial proportion; z = 1.96 gives 95 %.

    Unlike the normal approximation it stays inside [0, 1] and is sensible for 0 or n successes and small n.
    ``n == 0`` gives (0, 1): nothing is known.
    """
    if n < 0 or not 0 <= successes <= n:
        raise ValueError(f"wilson_interval: need 0 <= successes <= n, got {successes} of {n}")
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def _cell(trials: list[Mapping[str, Any]]) -> dict[str, Any]:
    n = len(trials)
    k = sum(1 for t in trials if t["success"])
    times = [t["time_s"] for t in trials if t["success"] and t.get("time_s") is not None]
    lo, hi = wilson_interval(k, n)
    return {
        "success_rate": round(k / n, 4) if n else None,
        "success_ci95": [round(lo, 4), round(hi, 4)],
        "successes": k,
        "n": n,
        "mean_time_s": round(sum(times) / len(times), 3) if times else None,
    }


def summarize(trials: Iterable[Mapping[str, Any]]) -> dict[str, Any]:
    """``{"success_rate", "success_ci95", "successes", "n", "mean_time_s", "per_object": {name: {...}}}``.

    ``mean_time_s`` averages the successful trials' ``time_s`` (first contact to the end, as in the paper);
    None when no trial succeeded."""
    rows = list(trials)
    out = _cell(rows)
    names = list(dict.fromkeys(t["object"] for t in rows))
    out["per_object"] = {name: _cell([t for t in rows if t["object"] == name]) for name in names}
    return out

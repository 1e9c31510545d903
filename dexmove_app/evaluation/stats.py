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
    arm = arm_summary(rows)
    if arm is not None:
        out["arm_summary"] = arm
    return out


def arm_summary(rows: list[Mapping[str, Any]]) -> dict[str, Any] | None:
    """Over the trials run on the FR3: how many had an arm link touching an object or the table, two of its
    links touching, a joint at a limit, a clamped (unreachable) wrist command; the peak joint speed. None when none ran on the arm."""
    arm = [t for t in rows if "arm_link_contacts" in t]
    if not arm:
        return None
    return {
        "trials": len(arm),
        "trials_with_link_contacts": sum(1 for t in arm if t["arm_link_contacts"] > 0),
        "trials_with_self_contacts": sum(1 for t in arm if t.get("arm_self_contacts", 0) > 0),
        "trials_with_limit_hits": sum(1 for t in arm if t["arm_limit_hits"] > 0),
        "trials_with_reach_clamps": sum(1 for t in arm if t.get("arm_reach_clamps", 0) > 0),
        "peak_joint_speed_rad_s": max(t["arm_peak_joint_speed_rad_s"] for t in arm),
        "peak_joint_speed_fraction": max(t["arm_peak_joint_speed_fraction"] for t in arm),
    }

"""``dexmove bench synth``: synthesis throughput (numbers, never assertions).

Runs the default configuration for a fixed number of work units with 1 worker (serially, in this
process) and, unless ``workers`` is 1, again with ``workers`` local processes on the *same* units
(so both measure the same work). Reports validated episodes per core-second (accepted episodes /
(wall seconds x workers)) and, because a shared machine's wall clock says little, per CPU-second
(the units' own CPU time, measured in the workers), the replay acceptance rate, the wall seconds per stage summed over
units, the speed-up of ``workers`` over one (wall) and the bytes a stored episode takes.
"""

from __future__ import annotations

import tempfile
import time
from collections import Counter
from pathlib import Path

from ..data.store import EpisodeStore
from .config import SynthConfig
from .parallel import iter_units


def _measure(config: SynthConfig, units: int, seed: int, backend: str, workers: int) -> dict:
    stage: Counter = Counter()
    counts: Counter = Counter()
    accepted = 0
    cpu = 0.0
    t0 = time.perf_counter()
    it = iter_units(seed, config, set(), backend, workers)
    n = 0
    try:
        for res in it:
            accepted += int(res.stats.get("accepted", 0))
            for k, v in res.stats.get("seconds", {}).items():
                if k == "cpu":
                    cpu += v
                else:
                    stage[k] += v
            for k, v in res.stats.items():
                if isinstance(v, int) and not isinstance(v, bool):
                    counts[k] += v
            n += 1
            if n >= units:
                break
    finally:
        getattr(it, "close", lambda: None)()
    wall = time.perf_counter() - t0
    return {"workers": workers, "units": n, "accepted": accepted, "wall_s": round(wall, 3),
            "cpu_s": round(cpu, 3), "episodes_per_core_s": round(accepted / (wall * workers), 3),
            "episodes_per_cpu_s": round(accepted / cpu, 3) if cpu > 0 else None,
            "accept_rate": round(counts["replay_ok"] / counts["replayed"], 4) if counts["replayed"] else 0.0,
            "stage_seconds": {k: round(v, 3) for k, v in sorted(stage.items())}, "counts": dict(counts)}


def bench_synth(units: int = 12, workers: int = 2, seed: int = 0, config: SynthConfig | None = None) -> dict:
    """Throughput of :func:`run_unit` over ``units`` units, 1 worker and ``workers`` workers."""
    config = config or SynthConfig()
    one = _measure(config, units, seed, "serial", 1)
    out = {"episodes_per_core_s": one["episodes_per_core_s"], "episodes_per_cpu_s": one["episodes_per_cpu_s"],
           "accept_rate": one["accept_rate"],
           "stage_seconds": one["stage_seconds"], "single": one}
    if workers > 1:
        many = _measure(config, units, seed, "local", workers)
        out["multi"] = many
        out["speedup"] = round(one["wall_s"] / many["wall_s"], 3) if many["wall_s"] else None
    with tempfile.TemporaryDirectory() as tmp:  # size on disk of what one run stores
        from .parallel import synthesize  # lazy: synthesis (MuJoCo, mink) loads only when it runs

        prog = synthesize(Path(tmp) / "ds", config, episodes=10**9, seed=seed, max_units=min(units, 4))

        st = EpisodeStore.open(Path(tmp) / "ds")
        out["bytes_per_1000_episodes"] = int(st.size_bytes() / st.num_episodes * 1000) if st.num_episodes else None
        out["size_sample_episodes"] = prog.episodes
    return out

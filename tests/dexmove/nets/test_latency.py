"""The latency benchmark's plumbing (timing targets live in `dexmove bench latency`, not here)."""

from __future__ import annotations

import numpy as np
import torch

from dexmove.nets import build_net, preset
from dexmove.nets.latency import _inputs, bench_latency, chunk_eager, chunk_fast


def test_fast_chunk_equals_the_eager_reference():
    torch.manual_seed(0)
    tafo, policy = (build_net(n, preset(n, "small")).eval() for n in ("tafonet", "policy"))
    x = _inputs(5, 5, np.random.default_rng(0))
    fast = chunk_fast(tafo, policy, x, 10)
    eager = chunk_eager(tafo, policy, x, 10)  # normalised canonical X_1 of the same chunk
    from dexmove.nets.features import current_frame, policy_decode_future
    from dexmove.nets.policy import _t

    h = {k: _t(v)[None] for k, v in x["hist"].items()}
    origin, yaw = current_frame(h["obj_pose"][:, -1])
    dec = policy_decode_future(policy.norm.denorm("x1", eager), {k: h[k][:, -1] for k in fast}, origin, yaw)
    for k in fast:
        assert np.allclose(fast[k], dec[k].numpy(), atol=1e-5), k


def test_bench_latency_reports_the_issue_keys():
    res = bench_latency(("small",), repeats=4, warmup=1, threads=1)
    for k in ("chunk_ms_median", "chunk_ms_p99", "contact_ms_median"):
        assert res[k] > 0
    small = res["configs"]["small"]
    assert small["sample_steps"] == 10 and small["speedup_vs_eager"] > 0
    assert res["threads"] == 1


def test_timings_stop_at_their_deadline_after_the_minimum_samples():
    import time

    from dexmove.nets.latency import MIN_SAMPLES, _timed

    calls = []

    def slow():
        calls.append(1)
        time.sleep(0.01)

    t0 = time.perf_counter()
    out = _timed(slow, repeats=1000, warmup=50, deadline_s=t0 + 0.1, min_warmup=2)
    assert time.perf_counter() - t0 < 0.3  # not 1050 calls of 10 ms
    assert MIN_SAMPLES <= len(out) <= 10 and np.all(out >= 9.0)
    calls.clear()
    out = _timed(slow, repeats=1000, warmup=50, deadline_s=time.perf_counter() - 1.0, min_warmup=4)
    assert len(out) == MIN_SAMPLES and len(calls) == 4 + MIN_SAMPLES  # past the deadline: the minimum only


def test_bench_latency_keeps_to_its_budget_and_says_how_many_samples():
    res = bench_latency(("small",), repeats=10_000, warmup=2, threads=1, budget_s=2.0)
    small = res["configs"]["small"]
    assert res["budget_s"] == 2.0 and set(small["samples"]) == {"chunk", "untraced", "eager", "tafonet", "contact"}
    assert 3 <= small["samples"]["chunk"] < 10_000  # stopped by the budget, not by --repeats


def test_bench_latency_times_the_shipped_checkpoints_by_default():
    from dexmove.nets.latency import SHIPPED

    res = bench_latency((SHIPPED, "small"), repeats=3, warmup=1, threads=1, budget_s=6.0)
    shipped, small = res["configs"][SHIPPED], res["configs"]["small"]
    assert res["timed"] == SHIPPED and res["chunk_ms_median"] == shipped["chunk_ms_median"]
    assert shipped["params"] != small["params"]  # the shipped policy is wider than the small preset
    assert shipped["sample_steps"] == 10 and shipped["chunk_ms_p99"] >= shipped["chunk_ms_median"] > 0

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

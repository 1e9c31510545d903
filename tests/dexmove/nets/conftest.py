"""Fixtures of the network tests: a small synthetic store and batches read from it."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from dexmove.data.windows import WindowReader
from dexmove.nets import build_net, preset
from dexmove.training.loop import fit_normalizer, to_torch
from dexmove.training.specs import window_spec

from .synthetic import make_store


@pytest.fixture(autouse=True, scope="module")
def one_thread():
    """One torch thread: on a shared 2-core machine a second thread waits for a core on every small op."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="session")
def store_path(tmp_path_factory):
    return make_store(tmp_path_factory.mktemp("nets") / "ds", episodes=10, frames=20)


@pytest.fixture(scope="session")
def fitted(store_path):
    """``fitted(network)`` -> (net with fitted normaliser, a torch batch of 8 samples)."""
    cache = {}

    def get(network: str, **cfg_over):
        key = (network, repr(sorted(cfg_over.items())))
        if key not in cache:
            torch.manual_seed(0)
            cfg = preset(network, "small")
            for k, v in cfg_over.items():
                setattr(cfg, k, v)
            reader = WindowReader([store_path], window_spec(network, cfg), 8, "all", seed=0)
            net = build_net(network, cfg)
            fit_normalizer(network, net, reader, 4)
            batch = to_torch(next(reader.batches()), torch.device("cpu"))
            cache[key] = (net, batch)
        net, batch = cache[key]
        return net, batch

    return get


def rng():
    return np.random.default_rng(0)

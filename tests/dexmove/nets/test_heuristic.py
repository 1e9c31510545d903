"""The heuristic force planner (ablation "w Heuristic Force") and the PointNet++ primitives."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from dexmove.nets.heuristic import HeuristicForceConfig, HeuristicForcePlanner
from dexmove.nets.pointnet2 import ball_query, farthest_point_sample


def test_heuristic_raises_force_only_on_slipping_fingers():
    planner = HeuristicForcePlanner(HeuristicForceConfig(t_f=5, increment_m=0.0002))
    tactile = np.zeros((5, 4, 33, 4), np.float32)
    tactile[:, :, :, 2] = 0.1
    tactile[-1, 1, :, 2] = 0.3  # finger 1: shear jumps at the current frame
    tactile[:, 2, :, 2] = 0.9  # finger 2: shear near the limit
    force = np.full((5, 4), 0.001, np.float32)
    contact = np.ones((5, 4), bool)
    contact[-1, 2] = False  # ... but finger 2 is not in contact now
    g = planner.plan(tactile, np.zeros((5, 3)), np.zeros(3), force, contact)
    assert g.shape == (1, 5, 4)
    assert np.allclose(g[0, :, 0], 0.001) and np.allclose(g[0, :, 2], 0.001) and np.allclose(g[0, :, 3], 0.001)
    assert np.allclose(g[0, :, 1], 0.0012)
    force[:] = 0.0029
    assert planner.plan(tactile, None, None, force, contact).max() <= 0.003  # capped at full scale
    with pytest.raises(ValueError, match="increment_m"):
        HeuristicForceConfig(increment_m=-1)


def test_farthest_point_sampling_spreads_points():
    g = torch.Generator().manual_seed(0)
    cluster = torch.randn(1, 200, 3, generator=g) * 0.01
    outliers = torch.tensor([[[1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0]]])
    xyz = torch.cat([cluster, outliers], dim=1)
    idx = farthest_point_sample(xyz, 4)
    assert set(idx[0, 1:].tolist()) == {200, 201, 202}  # the three far points come right after the start
    assert len(set(idx[0].tolist())) == 4


def test_ball_query_stays_in_the_ball():
    g = torch.Generator().manual_seed(1)
    xyz = torch.rand(2, 300, 3, generator=g)
    centres = xyz[:, :10]
    idx = ball_query(xyz, centres, 0.2, 16)
    assert idx.shape == (2, 10, 16)
    pts = torch.stack([xyz[b, idx[b]] for b in range(2)])
    d = (pts - centres.unsqueeze(2)).norm(dim=-1)
    assert (d <= 0.2 + 1e-6).all()

"""Flow matching, the Euler sampler, ReFlow and EMA on a 2-D toy: a mixture of two Gaussians."""

from __future__ import annotations

import copy

import pytest
import torch
from torch import nn

from dexmove.nets.flow import EMA, FlowNet, euler_integrate, reflow_pairs
from dexmove.nets.layers import FourierTime

MEANS = torch.tensor([[-2.0, 0.0], [2.0, 1.0]])
SPREAD = 0.3


def two_gaussians(n: int, g: torch.Generator) -> torch.Tensor:
    k = torch.randint(0, 2, (n,), generator=g)
    return MEANS[k] + SPREAD * torch.randn(n, 2, generator=g)


class Toy(FlowNet):
    def __init__(self):
        super().__init__()
        self.sample_shape = (2,)
        self.time = FourierTime(32, num_freqs=8, max_freq=8.0)
        self.net = nn.Sequential(nn.Linear(34, 96), nn.SiLU(), nn.Linear(96, 96), nn.SiLU(), nn.Linear(96, 2))

    def encode(self, cond):
        return None

    def velocity(self, x_t, t, ctx):
        return self.net(torch.cat([x_t, self.time(t)], dim=-1))


def _fit(model: FlowNet, steps: int, g: torch.Generator, teacher: FlowNet | None = None, lr: float = 3e-3) -> EMA:
    """Flow matching on fresh data, or (with ``teacher``) ReFlow on a fixed set of teacher pairs."""
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    ema = EMA(model, 0.99)
    if teacher is not None:
        x0_all, x1_all = reflow_pairs(teacher, {}, 100, generator=g, batch=8192)
    for _ in range(steps):
        if teacher is None:
            loss = model.flow_loss(two_gaussians(256, g), {}, generator=g)
        else:
            idx = torch.randint(0, len(x0_all), (256,), generator=g)
            loss = model.flow_loss(x1_all[idx], {}, x0=x0_all[idx], generator=g)
        opt.zero_grad()
        loss.backward()
        opt.step()
        ema.update(model)
    return ema


def _modes(x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Per-mode mean (2, 2), std (2, 2) and the fraction assigned to mode 1."""
    k = (torch.cdist(x, MEANS)).argmin(dim=1)
    means = torch.stack([x[k == i].mean(0) for i in range(2)])
    stds = torch.stack([x[k == i].std(0) for i in range(2)])
    return means, stds, (k == 1).float().mean()


@pytest.fixture(scope="module")
def trained():
    torch.manual_seed(0)
    g = torch.Generator().manual_seed(0)
    model = Toy()
    ema = _fit(model, 1000, g)
    return ema.module, g


def test_flow_matching_learns_two_gaussians(trained):
    model, _ = trained
    with torch.no_grad():
        x = model.sample({}, 100, generator=torch.Generator().manual_seed(1), batch=4000)
    means, stds, frac = _modes(x)
    assert torch.allclose(means, MEANS, atol=0.15), means
    assert torch.all((stds > 0.6 * SPREAD) & (stds < 1.6 * SPREAD)), stds
    assert 0.4 < float(frac) < 0.6
    assert float(x.mean(0)[0]).__abs__() < 0.25  # balanced modes


def test_reflow_ten_steps_match_hundred_steps(trained):
    teacher, g = trained
    student = copy.deepcopy(teacher).train()
    for p in student.parameters():
        p.requires_grad_(True)
    ema = _fit(student, 800, g, teacher=teacher, lr=2e-3)
    gen = torch.Generator().manual_seed(2)
    x0 = torch.randn(4000, 2, generator=gen)
    with torch.no_grad():
        ref = teacher.sample({}, 100, x0=x0)
        before = teacher.sample({}, 10, x0=x0)
        after = ema.module.sample({}, 10, x0=x0)
    err_before = (before - ref).norm(dim=1).mean()
    err_after = (after - ref).norm(dim=1).mean()
    # the straightened flow follows the 100-step coupling with 10 steps, and better than before ReFlow
    assert err_after < 0.2, err_after
    assert err_after < err_before
    m_ref, s_ref, f_ref = _modes(ref)
    m_a, s_a, f_a = _modes(after)
    assert torch.allclose(m_a, m_ref, atol=0.1)
    assert torch.allclose(s_a, s_ref, rtol=0.3)
    assert abs(float(f_a - f_ref)) < 0.03


def test_euler_integrates_exactly_a_constant_field():
    x0 = torch.randn(5, 3)
    v = torch.randn(5, 3)
    assert torch.allclose(euler_integrate(lambda x, t: v, x0, 7), x0 + v, atol=1e-6)
    with pytest.raises(ValueError, match="at least 1 step"):
        euler_integrate(lambda x, t: v, x0, 0)


def test_flow_loss_is_zero_for_the_exact_velocity():
    class Exact(FlowNet):
        sample_shape = (2,)

        def __init__(self):
            super().__init__()
            self.dummy = nn.Parameter(torch.zeros(()))

        def encode(self, cond):
            return cond["x1"]

        def velocity(self, x_t, t, x1):  # X_t = t X1 + (1-t) X0 -> X1 - X0 = (X1 - X_t) / (1 - t)
            return (x1 - x_t) / (1 - t[:, None])

    x1 = torch.randn(64, 2)
    assert float(Exact().flow_loss(x1, {"x1": x1})) < 1e-8


def test_ema_tracks_an_average_of_the_weights():
    m = nn.Linear(2, 1)
    ema = EMA(m, decay=0.5)
    with torch.no_grad():
        m.weight.fill_(1.0)
    for _ in range(200):
        ema.update(m)
    assert torch.allclose(ema.module.weight, m.weight, atol=1e-6)
    assert not ema.module.weight.requires_grad
    with pytest.raises(ValueError, match="decay"):
        EMA(m, 1.0)

"""Flow matching (Lipman et al. 2023; Liu et al. 2022), the Euler sampler, ReFlow and EMA weights.

**The maths.** A sample ``X_1`` of the data (a contact hand pose, or T_f future hand states) is joined to
a noise sample ``X_0 ~ N(0, I)`` by the straight path ``X_t = t X_1 + (1 - t) X_0``, ``t ~ U(0, 1)``,
whose velocity is the constant ``X_1 - X_0``. A network ``u(X_t, t, condition)`` is trained to regress it:

    L = E || (X_1 - X_0) - u(X_t, t, condition) ||^2

and sampling integrates ``dX/dt = u(X, t, condition)`` from a fresh ``X_0`` at t = 0 to t = 1 with N
Euler steps. **ReFlow** (Liu et al. 2022) straightens the learned flow: the trained model maps noise
``X_0`` to ``X_1' = ODE(X_0)`` with many steps, and fine-tuning on the straight paths between these
coupled pairs makes few-step (here 10-step) sampling match the many-step one.

:class:`FlowNet` is the contract both flow policies implement: :meth:`FlowNet.encode` turns the
condition into a context computed *once per sample* (the DexMove-Policy's encoder memory, the contact
policy's point-cloud feature) and :meth:`FlowNet.velocity` evaluates ``u`` against that context, so an
N-step sampler runs the encoder once and the velocity head N times.
"""

from __future__ import annotations

import copy
from abc import ABC, abstractmethod
from typing import Any

import torch
from torch import nn


class FlowNet(nn.Module, ABC):
    """A conditional velocity field ``u(X_t, t, condition)`` over samples of shape ``sample_shape``."""

    sample_shape: tuple[int, ...]

    @abstractmethod
    def encode(self, cond: dict[str, torch.Tensor]) -> Any:
        """The context of a batch of (normalised) conditions, reused across ODE steps."""

    @abstractmethod
    def velocity(self, x_t: torch.Tensor, t: torch.Tensor, ctx: Any) -> torch.Tensor:
        """``x_t`` (B, *sample_shape), ``t`` (B,) in [0, 1] -> velocity (B, *sample_shape)."""

    def forward(self, x_t: torch.Tensor, t: torch.Tensor, cond: dict[str, torch.Tensor]) -> torch.Tensor:
        return self.velocity(x_t, t, self.encode(cond))

    # ------------------------------------------------------------------ shared machinery
    def flow_loss(self, x1: torch.Tensor, cond: dict[str, torch.Tensor], x0: torch.Tensor | None = None,
                  generator: torch.Generator | None = None) -> torch.Tensor:
        """The flow-matching loss on a batch; with ``x0`` given (ReFlow pairs) the noise is not drawn."""
        b = x1.shape[0]
        if x0 is None:
            x0 = torch.randn(x1.shape, generator=generator, dtype=x1.dtype, device=x1.device)
        t = torch.rand((b,), generator=generator, dtype=x1.dtype, device=x1.device)
        tt = t.view(b, *([1] * (x1.dim() - 1)))
        x_t = tt * x1 + (1.0 - tt) * x0
        v = self.velocity(x_t, t, self.encode(cond))
        return ((v - (x1 - x0)) ** 2).flatten(1).sum(1).mean() / x1[0].numel()

    def sample(self, cond: dict[str, torch.Tensor], steps: int, x0: torch.Tensor | None = None,
               generator: torch.Generator | None = None, batch: int | None = None) -> torch.Tensor:
        """Euler integration of the flow from ``x0`` (drawn if None) in ``steps`` steps; the condition is
        encoded once. ``batch`` is needed only when ``cond`` is empty."""
        ctx = self.encode(cond)
        if x0 is None:
            b = batch if batch is not None else next(iter(cond.values())).shape[0]
            ref = next(self.parameters())
            x0 = torch.randn((b, *self.sample_shape), generator=generator, dtype=ref.dtype, device=ref.device)
        return euler_integrate(lambda x, t: self.velocity(x, t, ctx), x0, steps)


def euler_integrate(velocity, x0: torch.Tensor, steps: int) -> torch.Tensor:
    """Integrate ``dx/dt = velocity(x, t)`` from t = 0 to 1 with ``steps`` equal Euler steps."""
    if steps < 1:
        raise ValueError(f"the sampler needs at least 1 step, got {steps}")
    x = x0
    dt = 1.0 / steps
    t = torch.zeros(x0.shape[0], dtype=x0.dtype, device=x0.device)
    for i in range(steps):
        x = x + dt * velocity(x, t + i * dt)
    return x


@torch.no_grad()
def reflow_pairs(teacher: FlowNet, cond: dict[str, torch.Tensor], teacher_steps: int,
                 generator: torch.Generator | None = None, batch: int | None = None
                 ) -> tuple[torch.Tensor, torch.Tensor]:
    """Coupled ``(X_0, X_1')`` pairs: noise and where the teacher's ``teacher_steps``-step ODE takes it."""
    ref = next(teacher.parameters())
    b = batch if batch is not None else next(iter(cond.values())).shape[0]
    x0 = torch.randn((b, *teacher.sample_shape), generator=generator, dtype=ref.dtype, device=ref.device)
    return x0, teacher.sample(cond, teacher_steps, x0=x0)


class EMA:
    """Exponential moving average of a module's parameters and buffers: ``ema = decay ema + (1 - decay) w``.

    The averaged copy (:attr:`module`) is what validation, checkpoints and inference use. The decay
    warms up as ``min(decay, (1 + n) / (10 + n))`` after ``n`` updates."""

    def __init__(self, model: nn.Module, decay: float = 0.999):
        if not 0.0 <= decay < 1.0:
            raise ValueError(f"EMA decay must be in [0, 1), got {decay}")
        self.decay = decay
        self.module = copy.deepcopy(model).eval()
        for p in self.module.parameters():
            p.requires_grad_(False)
        self.updates = 0

    @torch.no_grad()
    def update(self, model: nn.Module) -> None:
        self.updates += 1
        d = min(self.decay, (1.0 + self.updates) / (10.0 + self.updates))
        for e, p in zip(self.module.parameters(), model.parameters(), strict=True):
            e.lerp_(p.detach(), 1.0 - d)
        for e, b in zip(self.module.buffers(), model.buffers(), strict=True):
            e.copy_(b)

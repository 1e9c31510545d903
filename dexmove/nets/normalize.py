"""Per-dimension normalisation ``(x - mean) / std`` with statistics fitted on the training data.

The statistics live as buffers of a :class:`Normalizer` module inside each network, so they are saved in
and restored from the checkpoint's safetensors with the weights. A dimension that is constant in the
training data (std below ``MIN_STD``) gets std 1, so it normalises to 0 instead of exploding.
"""

from __future__ import annotations

import torch
from torch import nn

MIN_STD = 1e-6


class Normalizer(nn.Module):
    """Named fields, each with ``mean`` and ``std`` of the field's trailing shape ``dims[name]``."""

    def __init__(self, dims: dict[str, tuple[int, ...]]):
        super().__init__()
        self.names = tuple(dims)
        for name, shape in dims.items():
            self.register_buffer(f"{name}_mean", torch.zeros(shape))
            self.register_buffer(f"{name}_std", torch.ones(shape))
        self.register_buffer("fitted", torch.zeros((), dtype=torch.bool))

    def norm(self, name: str, x: torch.Tensor) -> torch.Tensor:
        return (x - getattr(self, f"{name}_mean")) / getattr(self, f"{name}_std")

    def denorm(self, name: str, x: torch.Tensor) -> torch.Tensor:
        return x * getattr(self, f"{name}_std") + getattr(self, f"{name}_mean")

    @torch.no_grad()
    def set_stats(self, stats: dict[str, tuple[torch.Tensor, torch.Tensor]]) -> None:
        """Install ``{name: (mean, std)}`` for every field."""
        missing = set(self.names) - set(stats)
        if missing:
            raise ValueError(f"normalisation statistics missing for {sorted(missing)}")
        for name in self.names:
            mean, std = stats[name]
            getattr(self, f"{name}_mean").copy_(mean)
            s = std.clone()
            s[s < MIN_STD] = 1.0
            getattr(self, f"{name}_std").copy_(s)
        self.fitted.fill_(True)


class StatsAccumulator:
    """Running per-dimension mean and std of fields over many batches (float64 sums)."""

    def __init__(self):
        self._sum: dict[str, torch.Tensor] = {}
        self._sq: dict[str, torch.Tensor] = {}
        self._n: dict[str, int] = {}

    def add(self, name: str, x: torch.Tensor, feature_dims: int) -> None:
        """``x`` (..., *shape) where the last ``feature_dims`` axes are the field's shape."""
        shape = x.shape[x.dim() - feature_dims:]
        flat = x.detach().to(torch.float64).reshape(-1, *shape)
        if name not in self._sum:
            self._sum[name] = torch.zeros(shape, dtype=torch.float64)
            self._sq[name] = torch.zeros(shape, dtype=torch.float64)
            self._n[name] = 0
        self._sum[name] += flat.sum(0)
        self._sq[name] += (flat ** 2).sum(0)
        self._n[name] += flat.shape[0]

    def result(self) -> dict[str, tuple[torch.Tensor, torch.Tensor]]:
        out = {}
        for name, s in self._sum.items():
            n = max(self._n[name], 1)
            mean = s / n
            var = (self._sq[name] / n - mean ** 2).clamp_min(0.0)
            out[name] = (mean.float(), var.sqrt().float())
        return out

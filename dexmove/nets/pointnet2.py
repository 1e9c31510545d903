"""PointNet++ set abstraction (Qi et al. 2017) in plain PyTorch: farthest-point sampling, ball query,
shared MLP and max-pooling, then a global level. CPU friendly: no custom kernels.

Shapes: ``xyz`` (B, N, 3) metres, ``feat`` (B, N, C) or None.
"""

from __future__ import annotations

import torch
from torch import nn

from .configs import SetAbstractionConfig

GLOBAL_SCALE_M = 0.1
"""Centroid coordinates enter the global level divided by this (m), so they are of order one."""


def farthest_point_sample(xyz: torch.Tensor, npoint: int, start: torch.Tensor | None = None) -> torch.Tensor:
    """Indices (B, npoint) of ``npoint`` points chosen greedily, each the farthest from those chosen so far.

    ``start`` (B,) is the first index (default 0, deterministic)."""
    b, n, _ = xyz.shape
    if npoint > n:
        raise ValueError(f"farthest-point sampling of {npoint} points from a cloud of {n}")
    idx = torch.zeros(b, npoint, dtype=torch.long, device=xyz.device)
    dist = torch.full((b, n), float("inf"), dtype=xyz.dtype, device=xyz.device)
    cur = torch.zeros(b, dtype=torch.long, device=xyz.device) if start is None else start
    ar = torch.arange(b, device=xyz.device)
    for i in range(npoint):
        idx[:, i] = cur
        d = ((xyz - xyz[ar, cur].unsqueeze(1)) ** 2).sum(-1)
        dist = torch.minimum(dist, d)
        cur = dist.argmax(-1)
    return idx


def ball_query(xyz: torch.Tensor, centres: torch.Tensor, radius: float, nsample: int) -> torch.Tensor:
    """Indices (B, M, nsample) of up to ``nsample`` points within ``radius`` of each centre (B, M, 3).

    Balls with fewer points repeat their nearest point; an empty ball takes its nearest point."""
    d2 = torch.cdist(centres, xyz) ** 2  # (B, M, N)
    k = min(nsample, xyz.shape[1])
    near_d, near_i = d2.topk(k, dim=-1, largest=False)  # sorted nearest first
    inside = near_d <= radius * radius
    inside[..., 0] = True
    first = near_i[..., :1].expand_as(near_i)
    idx = torch.where(inside, near_i, first)
    if k < nsample:
        idx = torch.cat([idx, idx[..., :1].expand(*idx.shape[:-1], nsample - k)], dim=-1)
    return idx


def _gather(x: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """``x`` (B, N, C), ``idx`` (B, ...) -> (B, ..., C)."""
    b = x.shape[0]
    flat = idx.reshape(b, -1)
    out = torch.gather(x, 1, flat.unsqueeze(-1).expand(-1, -1, x.shape[-1]))
    return out.reshape(*idx.shape, x.shape[-1])


class SetAbstraction(nn.Module):
    """Sample ``npoint`` centroids, group ``nsample`` neighbours in a ball, shared MLP, max-pool."""

    def __init__(self, cfg: SetAbstractionConfig, in_channels: int):
        super().__init__()
        self.cfg = cfg
        layers: list[nn.Module] = []
        c = in_channels + 3
        for w in cfg.widths:
            layers += [nn.Linear(c, w), nn.LayerNorm(w), nn.GELU()]
            c = w
        self.mlp = nn.Sequential(*layers)
        self.out_channels = c

    def forward(self, xyz: torch.Tensor, feat: torch.Tensor | None) -> tuple[torch.Tensor, torch.Tensor]:
        """-> centroids (B, npoint, 3) and their features (B, npoint, out_channels)."""
        centres = _gather(xyz, farthest_point_sample(xyz, self.cfg.npoint))
        nbr = ball_query(xyz, centres, self.cfg.radius_m, self.cfg.nsample)
        rel = (_gather(xyz, nbr) - centres.unsqueeze(2)) / self.cfg.radius_m  # (B, M, K, 3), scale-free
        grouped = rel if feat is None else torch.cat([rel, _gather(feat, nbr)], dim=-1)
        return centres, self.mlp(grouped).amax(dim=2)


class PointNet2Encoder(nn.Module):
    """Set-abstraction levels then a global level (MLP on every remaining point + max-pool).

    ``forward(xyz)``: (B, N, 3) -> (B, out_dim), ``out_dim = global_widths[-1]``."""

    def __init__(self, levels: tuple[SetAbstractionConfig, ...], global_widths: tuple[int, ...]):
        super().__init__()
        self.levels = nn.ModuleList()
        c = 0
        for cfg in levels:
            level = SetAbstraction(cfg, c)
            self.levels.append(level)
            c = level.out_channels
        layers: list[nn.Module] = []
        c += 3
        for i, w in enumerate(global_widths):
            layers.append(nn.Linear(c, w))
            if i < len(global_widths) - 1:
                layers += [nn.LayerNorm(w), nn.GELU()]
            c = w
        self.global_mlp = nn.Sequential(*layers)
        self.out_dim = c

    def forward(self, xyz: torch.Tensor) -> torch.Tensor:
        feat = None
        for level in self.levels:
            xyz, feat = level(xyz, feat)
        xyz = xyz / GLOBAL_SCALE_M
        x = xyz if feat is None else torch.cat([xyz, feat], dim=-1)
        return self.global_mlp(x).amax(dim=1)

"""Building blocks shared by the three networks: FiLM, Fourier time features, MLPs and pre-norm
attention blocks whose cross-attention keys/values can be computed once and reused.

Shapes: ``B`` batch, ``L`` query tokens, ``S`` memory tokens, ``d`` model width.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn


class FiLM(nn.Module):
    """Feature-wise linear modulation (Perez et al. 2018): ``h * (1 + gamma(c)) + beta(c)``.

    ``gamma`` and ``beta`` start at zero, so an untrained FiLM is the identity."""

    def __init__(self, cond_dim: int, feat_dim: int):
        super().__init__()
        self.proj = nn.Linear(cond_dim, 2 * feat_dim)
        nn.init.zeros_(self.proj.weight)
        nn.init.zeros_(self.proj.bias)

    def forward(self, h: torch.Tensor, cond: torch.Tensor) -> torch.Tensor:
        """``h`` (..., feat_dim), ``cond`` (..., cond_dim) broadcastable to ``h``'s leading axes."""
        gamma, beta = self.proj(cond).chunk(2, dim=-1)
        return h * (1.0 + gamma) + beta


class FourierTime(nn.Module):
    """Continuous time embedding: fixed log-spaced Fourier features of ``t`` in [0, 1], then an MLP.

    ``forward(t)``: ``t`` (B,) -> (B, out_dim)."""

    def __init__(self, out_dim: int, num_freqs: int = 16, max_freq: float = 64.0):
        super().__init__()
        freqs = torch.exp(torch.linspace(0.0, math.log(max_freq), num_freqs)) * math.pi
        self.register_buffer("freqs", freqs, persistent=False)
        self.mlp = nn.Sequential(nn.Linear(2 * num_freqs + 1, out_dim), nn.SiLU(), nn.Linear(out_dim, out_dim))

    def forward(self, t: torch.Tensor) -> torch.Tensor:
        t = t.reshape(-1, 1).to(self.freqs.dtype)
        ang = t * self.freqs
        return self.mlp(torch.cat([t, ang.sin(), ang.cos()], dim=-1))


def mlp(dims: list[int] | tuple[int, ...], act: type[nn.Module] = nn.SiLU, last_act: bool = False) -> nn.Sequential:
    """Linear layers of widths ``dims[0] -> dims[1] -> ...`` with ``act`` between them."""
    layers: list[nn.Module] = []
    for i in range(len(dims) - 1):
        layers.append(nn.Linear(dims[i], dims[i + 1]))
        if i < len(dims) - 2 or last_act:
            layers.append(act())
    return nn.Sequential(*layers)


class Attention(nn.Module):
    """Multi-head attention with separate query and key/value projections.

    :meth:`kv` projects a memory once; :meth:`attend` uses such a cache, so a decoder that runs many
    times against the same memory (the ODE steps of one action chunk) projects it only once."""

    def __init__(self, d: int, heads: int, dropout: float = 0.0):
        super().__init__()
        if d % heads:
            raise ValueError(f"model width {d} is not divisible by {heads} heads")
        self.d, self.heads, self.dropout = d, heads, dropout
        self.q = nn.Linear(d, d)
        self.kv_proj = nn.Linear(d, 2 * d)
        self.out = nn.Linear(d, d)

    def _split(self, x: torch.Tensor) -> torch.Tensor:
        b, n, _ = x.shape
        return x.view(b, n, self.heads, self.d // self.heads).transpose(1, 2)

    def kv(self, mem: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``mem`` (B, S, d) -> keys and values (B, heads, S, d/heads)."""
        k, v = self.kv_proj(mem).chunk(2, dim=-1)
        return self._split(k), self._split(v)

    def attend(self, x: torch.Tensor, kv: tuple[torch.Tensor, torch.Tensor],
               mask: torch.Tensor | None = None) -> torch.Tensor:
        """``x`` (B, L, d) attends to cached ``kv``; ``mask`` (L, S) or (B, 1, L, S) bool, True = may attend."""
        q = self._split(self.q(x))
        p = self.dropout if self.training else 0.0
        o = F.scaled_dot_product_attention(q, kv[0], kv[1], attn_mask=mask, dropout_p=p)
        b, _, n, _ = o.shape
        return self.out(o.transpose(1, 2).reshape(b, n, self.d))

    def forward(self, x: torch.Tensor, mem: torch.Tensor | None = None,
                mask: torch.Tensor | None = None) -> torch.Tensor:
        return self.attend(x, self.kv(x if mem is None else mem), mask)


class EncoderBlock(nn.Module):
    """Pre-norm Transformer encoder layer: self-attention and a GELU feed-forward, both residual."""

    def __init__(self, d: int, heads: int, ff_mult: int = 4, dropout: float = 0.0):
        super().__init__()
        self.n1, self.n2 = nn.LayerNorm(d), nn.LayerNorm(d)
        self.attn = Attention(d, heads, dropout)
        self.ff = nn.Sequential(nn.Linear(d, ff_mult * d), nn.GELU(), nn.Linear(ff_mult * d, d))
        self.drop = nn.Dropout(dropout) if dropout > 0 else nn.Identity()

    def forward(self, x: torch.Tensor, mask: torch.Tensor | None = None) -> torch.Tensor:
        h = self.n1(x)
        x = x + self.drop(self.attn(h, h, mask))
        return x + self.drop(self.ff(self.n2(x)))


class DecoderBlock(nn.Module):
    """Pre-norm Transformer decoder layer: self-attention, cross-attention to a memory, feed-forward.

    The memory is passed as cached keys/values (:meth:`memory_kv`), computed once per memory."""

    def __init__(self, d: int, heads: int, ff_mult: int = 4, dropout: float = 0.0):
        super().__init__()
        self.n1, self.n2, self.n3 = nn.LayerNorm(d), nn.LayerNorm(d), nn.LayerNorm(d)
        self.self_attn = Attention(d, heads, dropout)
        self.cross_attn = Attention(d, heads, dropout)
        self.ff = nn.Sequential(nn.Linear(d, ff_mult * d), nn.GELU(), nn.Linear(ff_mult * d, d))
        self.drop = nn.Dropout(dropout) if dropout > 0 else nn.Identity()

    def memory_kv(self, mem: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Keys/values of the (already normalised) memory (B, S, d)."""
        return self.cross_attn.kv(mem)

    def forward(self, x: torch.Tensor, mem_kv: tuple[torch.Tensor, torch.Tensor]) -> torch.Tensor:
        h = self.n1(x)
        x = x + self.drop(self.self_attn(h, h))
        x = x + self.drop(self.cross_attn.attend(self.n2(x), mem_kv))
        return x + self.drop(self.ff(self.n3(x)))

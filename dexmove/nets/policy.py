"""DexMove-Policy (paper Sec. 4.2, Appx. A.3.3): a goal-conditioned flow-matching Transformer over the
next T_f hand states.

**Encoder (once per action chunk).** The T_p history frames (eq. 9, canonical, :mod:`.features`) become
T_p past tokens (a linear projection, a learnable position embedding and a padded-frame flag), the global
target (relative to the object) one target token; a Transformer encoder fuses them. **Memory** ``M``
((T_p + 2) x d) is these T_p + 1 encoded tokens plus the *time token* (Fourier features of t + MLP).
The time token is appended after the encoder's self-attention instead of passing through it, so the
T_p + 1 encoded tokens - and the decoder's cross-attention keys and values of them - are computed once
and reused by every ODE step; only the one time token is projected per step.

**Decoder (every ODE step).** Queries: ``X_t`` (T_f x 73) and the planned forces ``G_{1:T_f}`` (T_f x F)
are linearly projected to d and fused by FiLM (G modulates X_t), plus a learnable position embedding and
a time embedding; a Transformer decoder (self-attention, cross-attention to M) outputs the velocity.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from .configs import PolicyConfig
from .features import (
    POLICY_ARRAYS,
    POLICY_HAND_ARRAYS,
    POLICY_OUT_DIM,
    POLICY_PLAN_ARRAYS,
    F,
    current_frame,
    policy_decode_future,
    policy_fields,
    policy_hist_dim,
    policy_history,
)
from .flow import FlowNet
from .frames import pose2d_to_canon
from .layers import DecoderBlock, EncoderBlock, FiLM, FourierTime
from .normalize import Normalizer
from .tracing import Traceable


class DexMovePolicy(FlowNet, Traceable):
    """``encode(cond)`` -> memory cache; ``velocity(x_t (B, T_f, 73), t (B,), ctx)`` -> (B, T_f, 73)."""

    def __init__(self, cfg: PolicyConfig):
        super().__init__()
        self.cfg = cfg
        d = cfg.d_model
        self.sample_shape = (cfg.t_f, POLICY_OUT_DIM)
        hist_dim = policy_hist_dim(cfg.uses_command)
        self.norm = Normalizer({"hist": (hist_dim,), "target": (3,), "force_plan": (F,),
                                "x1": (cfg.t_f, POLICY_OUT_DIM)})
        self.hist_proj = nn.Linear(hist_dim + 1, d)
        self.hist_pos = nn.Parameter(torch.randn(cfg.t_p, d) * 0.02)
        self.target_proj = nn.Linear(3, d)
        self.type_emb = nn.Parameter(torch.randn(3, d) * 0.02)  # past, target, time
        self.encoder = nn.ModuleList(EncoderBlock(d, cfg.heads, cfg.ff_mult, cfg.dropout)
                                     for _ in range(cfg.enc_layers))
        self.enc_norm = nn.LayerNorm(d)
        self.time = FourierTime(d)
        self.time_token = nn.Linear(d, d)
        self.time_add = nn.Linear(d, d)
        self.x_proj = nn.Linear(POLICY_OUT_DIM, d)
        self.g_proj = nn.Sequential(nn.Linear(F, d), nn.SiLU())
        self.film = FiLM(d, d)
        self.query_pos = nn.Parameter(torch.randn(cfg.t_f, d) * 0.02)
        self.decoder = nn.ModuleList(DecoderBlock(d, cfg.heads, cfg.ff_mult, cfg.dropout)
                                     for _ in range(cfg.dec_layers))
        self.out_norm = nn.LayerNorm(d)
        self.out = nn.Linear(d, POLICY_OUT_DIM)

    # ------------------------------------------------------------------ flow contract
    def encode(self, cond: dict[str, torch.Tensor]):
        """``cond``: normalised ``hist`` (B, T_p, 166), ``hist_mask`` (B, T_p), ``target`` (B, 3), ``force_plan``
        (B, T_f, F). Returns the per-layer cross-attention keys/values of the encoded tokens and FiLM's
        (gamma, beta) from the planned forces G - everything that does not depend on X_t or t."""
        hist = torch.cat([cond["hist"], cond["hist_mask"].unsqueeze(-1)], dim=-1)
        past = self.hist_proj(hist) + self.hist_pos + self.type_emb[0]
        tgt = (self.target_proj(cond["target"]) + self.type_emb[1]).unsqueeze(1)
        x = torch.cat([past, tgt], dim=1)
        for block in self.encoder:
            x = block(x)
        mem = self.enc_norm(x)
        kv = [blk.memory_kv(mem) for blk in self.decoder]
        gamma, beta = self.film.proj(self.g_proj(cond["force_plan"])).chunk(2, dim=-1)
        return kv, (1.0 + gamma, beta)

    def time_terms(self, t: torch.Tensor) -> tuple[list, torch.Tensor]:
        """What depends on t only: per decoder layer the keys/values of the time token (M's last row),
        and the query time embedding (B, 1, d)."""
        te = self.time(t)  # (B, d)
        tok = self.enc_norm(self.time_token(te) + self.type_emb[2]).unsqueeze(1)  # (B, 1, d)
        return [blk.memory_kv(tok) for blk in self.decoder], self.time_add(te).unsqueeze(1)

    def velocity(self, x_t, t, ctx):
        return self._velocity(x_t, self.time_terms(t), ctx)

    def _velocity(self, x_t, terms, ctx):
        kv, (scale, shift) = ctx
        kv_t, t_add = terms
        q = self.x_proj(x_t) * scale + shift + self.query_pos + t_add
        for blk, (k, v), (kt, vt) in zip(self.decoder, kv, kv_t, strict=True):
            q = blk(q, (torch.cat([k, kt], dim=2), torch.cat([v, vt], dim=2)))
        return self.out(self.out_norm(q))

    def sample(self, cond, steps, x0=None, generator=None, batch=None):
        """Euler sampling with the memory and all ``steps`` time terms computed before the first step."""
        if steps < 1:
            raise ValueError(f"the sampler needs at least 1 step, got {steps}")
        ctx = self.encode(cond)
        b = cond["hist"].shape[0]
        if x0 is None:
            x0 = torch.randn((b, *self.sample_shape), generator=generator, dtype=cond["hist"].dtype)
        times = torch.arange(steps, dtype=x0.dtype).repeat_interleave(b) / steps  # (steps * B,)
        kv_all, add_all = self.time_terms(times)
        x, dt = x0, 1.0 / steps
        for i in range(steps):
            sl = slice(i * b, (i + 1) * b)
            terms = ([(k[sl], v[sl]) for k, v in kv_all], add_all[sl])
            x = x + dt * self._velocity(x, terms, ctx)
        return x

    # ------------------------------------------------------------------ data
    def prepare(self, batch: dict[str, torch.Tensor]) -> tuple[dict[str, torch.Tensor], torch.Tensor | None]:
        """A window batch -> (normalised condition, normalised X_1)."""
        f = policy_fields(batch, self.cfg.uses_command)
        cond = {"hist": self.norm.norm("hist", f["hist"]), "hist_mask": f["hist_mask"],
                "target": self.norm.norm("target", f["target"]),
                "force_plan": self.norm.norm("force_plan", f["force_plan"])}
        return cond, self.norm.norm("x1", f["x1"])

    def loss(self, batch, generator=None):
        cond, x1 = self.prepare(batch)
        return self.flow_loss(x1, cond, generator=generator)

    # ------------------------------------------------------------------ inference
    def _history(self, history: dict) -> dict[str, torch.Tensor]:
        """The history tensors the network reads: :data:`POLICY_ARRAYS`, and with ``cfg.uses_command`` the
        commands (``*_plan``; a history without them is taken as commanded exactly where measured)."""
        names = POLICY_ARRAYS + (POLICY_PLAN_ARRAYS if self.cfg.uses_command else ())
        return {n: _t(history[n] if n in history else history[n[: -len("_plan")]]) for n in names}

    def condition(self, history: dict, target, force_plan, hist_mask=None) -> tuple[dict, dict, tuple]:
        """Table-frame inputs -> (normalised condition, current hand state, canonical frame)."""
        h = self._history(history)
        if h["a_hand"].dim() == 2:
            h = {n: v.unsqueeze(0) for n, v in h.items()}
        b, tp = h["a_hand"].shape[:2]
        if tp != self.cfg.t_p:
            raise ValueError(f"history has {tp} frames, the policy was built for T_p = {self.cfg.t_p}")
        g = _t(force_plan).reshape(b, self.cfg.t_f, F)
        mask = torch.ones(b, tp, dtype=torch.bool) if hist_mask is None else _t(hist_mask).reshape(b, tp).bool()
        tgt = _t(target).reshape(-1, 3).expand(b, 3)
        batch = {**{f"hist.{n}": v for n, v in h.items()}, "hist_mask": mask, "ep.target": tgt,
                 "fut.force": g, **{f"fut.{n}": h[n][:, -1:].expand(b, self.cfg.t_f, *h[n].shape[2:])
                                    for n in POLICY_HAND_ARRAYS}}
        cond, _ = self.prepare(batch)
        cur = {n: h[n][:, -1] for n in POLICY_HAND_ARRAYS}
        return cond, cur, current_frame(h["obj_pose"][:, -1])

    @torch.inference_mode()
    def predict(self, history: dict, target, force_plan, hist_mask=None, steps: int | None = None,
                seed: int | None = None, trace: bool = True, noise_scale: float = 1.0) -> dict[str, np.ndarray]:
        """The next T_f hand states in the table frame.

        ``history``: the T_p most recent frames of ``p_hand`` (T_p, 16, 3), ``a_hand`` (T_p, 16),
        ``wrist_rot6d`` (T_p, 6), ``wrist_pos`` (T_p, 3), ``obj_pose`` (T_p, 3), ``contact_pos`` (T_p, 4, 3),
        ``force`` (T_p, 4) m and ``in_contact`` (T_p, 4), oldest first, each optionally with a leading
        batch axis; ``target`` (3,) goal (x, y, yaw); ``force_plan`` (T_f, 4) planned indentation G (m,
        from TaFo-Net or the heuristic planner); ``hist_mask`` (T_p,) False for padded frames. Returns
        ``p_hand`` (B, T_f, 16, 3), ``a_hand`` (B, T_f, 16), ``wrist_rot6d`` (B, T_f, 6), ``wrist_pos``
        (B, T_f, 3). The encoder runs once; ``steps`` Euler steps (default ``cfg.sample_steps``) reuse its
        memory. With ``trace`` the whole chunk runs as a cached TorchScript trace (same numbers).
        ``noise_scale`` scales the flow's start noise X_0 (1: sampling as trained; 0: every seed starts at
        the noise mean, one deterministic chunk)."""
        steps = steps or self.cfg.sample_steps
        h = self._history(history)
        if h["a_hand"].dim() == 2:
            h = {n: v.unsqueeze(0) for n, v in h.items()}
        b, tp = h["a_hand"].shape[:2]
        if tp != self.cfg.t_p:
            raise ValueError(f"history has {tp} frames, the policy was built for T_p = {self.cfg.t_p}")
        mask = torch.ones(b, tp) if hist_mask is None else _t(hist_mask).reshape(b, tp).float()
        g = _t(force_plan).reshape(b, self.cfg.t_f, F)
        tgt = _t(target).reshape(-1, 3).expand(b, 3).contiguous()
        gen = torch.Generator().manual_seed(seed) if seed is not None else None
        x0 = torch.randn((b, *self.sample_shape), generator=gen) * float(noise_scale)
        args = (*(h[n].float() for n in POLICY_ARRAYS), mask, tgt, g, x0,
                *(h[n].float() for n in POLICY_PLAN_ARRAYS if n in h))
        if trace and not self.training:
            fn = self.traces.get(("chunk", b, steps), lambda: _Chunk(self, steps), args)
        else:
            fn = _Chunk(self, steps)
        out = fn(*args)
        return {n: v.numpy() for n, v in zip(POLICY_HAND_ARRAYS, out, strict=True)}


class _Chunk(nn.Module):
    """Table-frame tensors in, table-frame hand states out: features, normalisation, sampling, decoding."""

    def __init__(self, policy: DexMovePolicy, steps: int):
        super().__init__()
        self.policy, self.steps = policy, steps

    def forward(self, p_hand, a_hand, wrist_rot6d, wrist_pos, obj_pose, contact_pos, force, in_contact, mask,
                target, force_plan, x0, *commands):
        """``commands``: ``a_hand_plan``, ``wrist_rot6d_plan``, ``wrist_pos_plan`` (B, T_p, ...) when the
        policy reads them (``cfg.uses_command``)."""
        p = self.policy
        h = dict(zip(POLICY_ARRAYS, (p_hand, a_hand, wrist_rot6d, wrist_pos, obj_pose, contact_pos, force,
                                     in_contact), strict=True))
        cmd = dict(zip(POLICY_PLAN_ARRAYS, commands, strict=True)) if commands else None
        origin, yaw = current_frame(obj_pose[:, -1])
        cond = {"hist": p.norm.norm("hist", policy_history(h, origin, yaw, cmd)), "hist_mask": mask,
                "target": p.norm.norm("target", pose2d_to_canon(target, origin, yaw)),
                "force_plan": p.norm.norm("force_plan", force_plan)}
        x = p.sample(cond, self.steps, x0=x0)
        cur = {n: h[n][:, -1] for n in POLICY_HAND_ARRAYS}
        out = policy_decode_future(p.norm.denorm("x1", x), cur, origin, yaw)
        return tuple(out[n] for n in POLICY_HAND_ARRAYS)


def _t(x) -> torch.Tensor:
    if isinstance(x, torch.Tensor):
        return x.float() if x.dtype != torch.bool else x
    a = np.asarray(x)
    return torch.from_numpy(a) if a.dtype == bool else torch.as_tensor(a, dtype=torch.float32)

"""TaFo-Net (paper Sec. 4.3): predicts the next T_f tactile vector fields ``V_{1:T_f}`` (T_f, F, 33, 4) from
the last T_p fields, the past object poses and the target, and extracts the planned forces G from them.

Three stages:

1. **Per-finger spatial encoding.** Each finger's field at each frame, V_{t,f} (33, C), is a set of 33
   marker tokens: a projection of the marker's channels plus a learnable embedding per marker and a
   *geometry-informed* one (a projection of the marker's position, normal, polar and azimuth angles on
   the fingertip, ``hardware.tactile_layout.marker_layout``). A light Transformer mixes them; their mean
   is the finger token U_{t,f}.
2. **Cross-finger attention.** At each frame the F finger tokens plus finger-type embeddings g_f go
   through multi-head self-attention across fingers (``cross_finger=False`` removes it: ablation).
3. **Finger-wise causal temporal attention.** The tokens of the T_p history frames, merged with an
   embedding of the past object pose (canonical) and the target, and T_f x F query tokens for the future
   frames form one sequence; a query at time i attends only to tokens at times <= i, across all fingers.
   Each future token is decoded to that finger's field, as a residual to the last observed field (the
   output layer starts at zero, so an untrained TaFo-Net is the persistence forecast V_t = V_0).

In training, history frames, finger tokens and markers are dropped at random (replaced by learned mask
tokens; the current frame is never dropped). Padded history frames (episode start) always get the frame
mask token. ``use_shear=False`` keeps only the normal channel (ablation "w/o Shear Force").

**G from V.** ``force_from_field``: the normal channel is local indentation / ``depth_scale_m`` (3 mm),
and the deepest marker sits next to where the indenter presses, so
``G = depth_scale_m * max_k V[k, 3] + mean_marker_gap_m()`` (~0.15 mm, the mean of the deepest marker's
under-read ``r (1 - cos theta)``) where any marker is indented, else 0; metres, the schema's ``force`` =
indentation depth D_sensor (eq. 4). Saturates at 3 mm + the gap.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import torch
from torch import nn

from hardware.tactile_layout import NUM_CHANNELS, NUM_MARKERS, RING_POLAR_DEG, TactileScales, marker_layout

from .configs import TafoConfig
from .features import F, current_frame, tafo_fields
from .frames import pose2d_to_canon
from .layers import EncoderBlock
from .normalize import Normalizer
from .tracing import Traceable

NORMAL_CHANNEL = 3


def marker_geometry() -> torch.Tensor:
    """(33, 9) geometric features of the markers: position / r (3), normal (3), polar angle (rad),
    cos and sin of the azimuth."""
    lay = marker_layout()
    feats = np.concatenate([lay.positions_m / lay.radius_m, lay.normals, lay.polar_rad[:, None],
                            np.cos(lay.azimuth_rad)[:, None], np.sin(lay.azimuth_rad)[:, None]], axis=1)
    return torch.as_tensor(feats, dtype=torch.float32)


DEFAULT_SCALES = TactileScales()
MIN_PEAK = 0.02
"""Normal-channel reading (fraction of full scale, 0.06 mm) below which a finger counts as not pressing."""


@lru_cache(maxsize=4)
def mean_marker_gap_m(radius_m: float | None = None) -> float:
    """Mean under-read (m) of the deepest marker: ``r (1 - cos theta)``, theta the angle from a contact
    point to its nearest marker, averaged over contact points spread evenly (Fibonacci lattice) on the
    marker-covered cap (polar angle <= the outer ring's). About 0.15 mm for the 12 mm fingertip."""
    lay = marker_layout() if radius_m is None else marker_layout(radius_m)
    n = 20000
    k = np.arange(n) + 0.5
    z = 1 - k / n * (1 - np.cos(np.deg2rad(RING_POLAR_DEG[-1])))  # even in area over the cap
    phi = np.pi * (1 + 5 ** 0.5) * k
    rho = np.sqrt(1 - z ** 2)
    d_axis = np.stack([rho * np.cos(phi), rho * np.sin(phi), z], axis=1)
    # rotate the lattice from +z onto the sensor axis (a rotation about y by the tilt)
    a = lay.axis
    t = np.arctan2(a[0], a[2])
    R = np.array([[np.cos(t), 0, np.sin(t)], [0, 1, 0], [-np.sin(t), 0, np.cos(t)]])
    d = d_axis @ R.T
    return float(np.mean(lay.radius_m * (1 - (d @ lay.normals.T).max(axis=1))))


def force_from_field(v: torch.Tensor, scales: TactileScales = DEFAULT_SCALES) -> torch.Tensor:
    """Per-finger indentation G (m) from fields ``v`` (..., 33, 4).

    ``G = depth_scale_m * max_k clip(V[k, 3], 0, 1) + mean_marker_gap_m()`` where the deepest marker reads
    more than ``MIN_PEAK`` of full scale, else 0 (a predicted field's small positive noise is no contact): the deepest marker reads the indentation minus the gap ``r (1 - cos theta)`` to the contact
    point, whose mean over the cap is added back (on the project's simulated data this removes a
    -0.13 to -0.16 mm bias)."""
    peak = v[..., NORMAL_CHANNEL].clamp(0.0, 1.0).amax(dim=-1)
    return torch.where(peak > MIN_PEAK, scales.depth_scale_m * peak + mean_marker_gap_m(), torch.zeros_like(peak))


def temporal_causal_mask(t_p: int, t_f: int, fingers: int) -> torch.Tensor:
    """(L, L) bool, L = (t_p + t_f) * fingers, tokens ordered time-major: True where the query's time
    index >= the key's (a query sees every finger at its own and earlier times)."""
    times = torch.arange(t_p + t_f).repeat_interleave(fingers)
    return times[:, None] >= times[None, :]


class TaFoNet(Traceable):
    """``forward(cond)`` -> predicted fields (B, T_f, F, 33, C_out) and all temporal tokens (B, L, d)."""

    def __init__(self, cfg: TafoConfig):
        super().__init__()
        self.cfg = cfg
        d = cfg.d_model
        self.c_in = NUM_CHANNELS if cfg.use_shear else 1
        self.norm = Normalizer({"obj": (3,), "target": (3,)})
        self.register_buffer("geom", marker_geometry(), persistent=False)
        self.marker_in = nn.Linear(self.c_in, d)
        self.marker_emb = nn.Parameter(torch.randn(NUM_MARKERS, d) * 0.02)
        self.geom_proj = nn.Linear(self.geom.shape[1], d)
        self.marker_mask = nn.Parameter(torch.zeros(d))
        self.marker_blocks = nn.ModuleList(EncoderBlock(d, cfg.heads, cfg.ff_mult) for _ in range(cfg.marker_layers))
        self.finger_out = nn.Sequential(nn.LayerNorm(d), nn.Linear(d, d))
        self.finger_emb = nn.Parameter(torch.randn(F, d) * 0.02)
        self.finger_mask = nn.Parameter(torch.zeros(d))
        self.frame_mask = nn.Parameter(torch.zeros(d))
        self.cross_blocks = nn.ModuleList(EncoderBlock(d, cfg.heads, cfg.ff_mult)
                                          for _ in range(cfg.cross_layers if cfg.cross_finger else 0))
        self.state_proj = nn.Linear(6, d)
        self.time_emb = nn.Parameter(torch.randn(cfg.t_p + cfg.t_f, d) * 0.02)
        self.query = nn.Parameter(torch.randn(cfg.t_f, d) * 0.02)
        self.temporal_blocks = nn.ModuleList(EncoderBlock(d, cfg.heads, cfg.ff_mult)
                                             for _ in range(cfg.temporal_layers))
        self.register_buffer("causal", temporal_causal_mask(cfg.t_p, cfg.t_f, F), persistent=False)
        self.head = nn.Sequential(nn.LayerNorm(d), nn.Linear(d, NUM_MARKERS * self.c_in))
        nn.init.zeros_(self.head[1].weight)  # start as the persistence forecast V_{1:T_f} = V_0
        nn.init.zeros_(self.head[1].bias)

    def _channels(self, v: torch.Tensor) -> torch.Tensor:
        return v if self.cfg.use_shear else v[..., NORMAL_CHANNEL:NORMAL_CHANNEL + 1]

    def forward(self, cond: dict[str, torch.Tensor], generator: torch.Generator | None = None):
        """``cond``: ``tactile`` (B, T_p, F, 33, 4), normalised canonical ``obj`` (B, T_p, 3) and ``target``
        (B, 3), ``hist_mask`` (B, T_p) bool. Dropout draws from ``generator`` (training only)."""
        cfg, d = self.cfg, self.cfg.d_model
        v = self._channels(cond["tactile"])
        b, tp = v.shape[:2]
        drop = self.training

        def bern(shape, p):
            if not drop or p <= 0:
                return None
            return torch.rand(shape, generator=generator, device=v.device) < p

        # (i) per-finger spatial encoding over markers
        tok = self.marker_in(v) + self.marker_emb + self.geom_proj(self.geom)  # (B, T_p, F, 33, d)
        m = bern((b, tp, F, NUM_MARKERS), cfg.drop_marker)
        if m is not None:
            tok = torch.where(m.unsqueeze(-1), self.marker_mask, tok)
        x = tok.reshape(b * tp * F, NUM_MARKERS, d)
        for blk in self.marker_blocks:
            x = blk(x)
        u = self.finger_out(x.mean(dim=1)).reshape(b, tp, F, d)
        fm = bern((b, tp, F), cfg.drop_finger)
        if fm is not None:
            u = torch.where(fm.unsqueeze(-1), self.finger_mask, u)
        # (ii) cross-finger attention with finger-type embeddings
        u = u + self.finger_emb
        x = u.reshape(b * tp, F, d)
        for blk in self.cross_blocks:
            x = blk(x)
        u = x.reshape(b, tp, F, d)
        # frame dropout (never the current frame) and padded frames
        gone = ~cond["hist_mask"].bool()
        tm = bern((b, tp), cfg.drop_time)
        if tm is not None:
            tm[:, -1] = False
            gone = gone | tm
        u = torch.where(gone[..., None, None], self.frame_mask + self.finger_emb, u)
        # (iii) merge with the object states and target, finger-wise causal temporal attention
        tgt = cond["target"]
        state = self.state_proj(torch.cat([cond["obj"], tgt[:, None].expand(b, tp, 3)], dim=-1))  # (B, T_p, d)
        hist = u + state[:, :, None]
        fut_state = self.state_proj(torch.cat([cond["obj"][:, -1], tgt], dim=-1))  # (B, d)
        fut = (self.query[:, None] + self.finger_emb)[None] + fut_state[:, None, None]  # (B, T_f, F, d)
        seq = torch.cat([hist, fut.expand(b, -1, -1, -1)], dim=1) + self.time_emb[None, :, None]
        x = seq.reshape(b, (tp + cfg.t_f) * F, d)
        for blk in self.temporal_blocks:
            x = blk(x, self.causal)
        out = self.head(x[:, tp * F:]).reshape(b, cfg.t_f, F, NUM_MARKERS, self.c_in)
        return v[:, -1:] + out, x

    # ------------------------------------------------------------------ data
    def prepare(self, batch: dict[str, torch.Tensor]) -> tuple[dict[str, torch.Tensor], torch.Tensor | None]:
        f = tafo_fields(batch)
        cond = {"tactile": f["tactile"], "hist_mask": f["hist_mask"], "obj": self.norm.norm("obj", f["obj"]),
                "target": self.norm.norm("target", f["target"])}
        target = self._channels(f["v_future"]) if "v_future" in f else None
        return cond, target

    def loss(self, batch, generator=None) -> torch.Tensor:
        """Eq. (11), averaged over the T_f x F terms and the batch: mean_b (1/(T_f F)) sum_{t,f} ||V^ - V||^2
        (channels weighted by ``cfg.channel_weights``, all 1 by default)."""
        cond, target = self.prepare(batch)
        pred, _ = self(cond, generator)
        return self.rec_loss(pred, target)

    def rec_loss(self, pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        w = torch.as_tensor(self.cfg.channel_weights, dtype=pred.dtype, device=pred.device)
        if not self.cfg.use_shear:
            w = w[NORMAL_CHANNEL:NORMAL_CHANNEL + 1]
        return (((pred - target) ** 2) * w).sum(dim=(-1, -2)).mean()

    @torch.no_grad()
    def force_errors(self, batch: dict[str, torch.Tensor]) -> dict[str, float]:
        """Validation figures in millimetres: mean absolute error of G from the predicted fields against G
        from the true future fields, and of the persistence baseline (G of the current field)."""
        cond, target = self.prepare(batch)
        pred, _ = self(cond)
        full = self.decode(pred)["tactile"]
        true = self.decode(target)["tactile"] if self.cfg.use_shear else _normal_only(target)
        last = _normal_only(self._channels(cond["tactile"][:, -1:]).expand_as(target)) if not self.cfg.use_shear \
            else cond["tactile"][:, -1:].expand_as(full)
        g_true = force_from_field(true)
        return {"force_mae_mm": float((force_from_field(full) - g_true).abs().mean()) * 1e3,
                "persistence_force_mae_mm": float((force_from_field(last) - g_true).abs().mean()) * 1e3}

    # ------------------------------------------------------------------ inference
    @torch.inference_mode()
    def predict(self, tactile, obj_pose, target, hist_mask=None, trace: bool = True) -> dict[str, np.ndarray]:
        """Planned fields and forces.

        ``tactile`` (T_p, F, 33, 4) normalised V, ``obj_pose`` (T_p, 3) table-frame (x, y, yaw), oldest
        first, ``target`` (3,), each optionally with a leading batch axis; ``hist_mask`` (T_p,) False for
        padded frames. Returns ``tactile`` (B, T_f, F, 33, 4) (shear channels zero without shear) clipped
        to the channel ranges, and ``force`` (B, T_f, F) = G in metres (:func:`force_from_field`). With
        ``trace`` it runs as a cached TorchScript trace (same numbers)."""
        v = torch.as_tensor(np.asarray(tactile, dtype=np.float32))
        if v.dim() == 4:
            v = v.unsqueeze(0)
        b, tp = v.shape[:2]
        obj = torch.as_tensor(np.asarray(obj_pose, dtype=np.float32)).reshape(b, tp, 3)
        tgt = torch.as_tensor(np.asarray(target, dtype=np.float32)).reshape(-1, 3).expand(b, 3).contiguous()
        mask = torch.ones(b, tp) if hist_mask is None else \
            torch.as_tensor(np.asarray(hist_mask, dtype=np.float32)).reshape(b, tp)
        args = (v, obj, tgt, mask)
        fn = self.traces.get(("chunk", b), lambda: _TafoChunk(self), args) if trace and not self.training \
            else _TafoChunk(self)
        field, force = fn(*args)
        return {"tactile": field.numpy(), "force": force.numpy()}

    def condition(self, tactile, obj_pose, target, hist_mask) -> dict[str, torch.Tensor]:
        """Table-frame tensors (B, T_p, F, 33, 4), (B, T_p, 3), (B, 3), (B, T_p) -> the normalised condition."""
        origin, yaw = current_frame(obj_pose[:, -1])
        return {"tactile": tactile, "hist_mask": hist_mask > 0.5,
                "obj": self.norm.norm("obj", pose2d_to_canon(obj_pose, origin, yaw)),
                "target": self.norm.norm("target", pose2d_to_canon(target, origin, yaw))}

    def decode(self, pred: torch.Tensor) -> dict[str, torch.Tensor]:
        if self.cfg.use_shear:
            full = torch.cat([pred[..., :2].clamp(-1, 1), pred[..., 2:].clamp(0, 1)], dim=-1)
        else:
            zeros = torch.zeros_like(pred).expand(*pred.shape[:-1], NORMAL_CHANNEL)
            full = torch.cat([zeros, pred.clamp(0, 1)], dim=-1)
        return {"tactile": full, "force": force_from_field(full)}


def _normal_only(v1: torch.Tensor) -> torch.Tensor:
    """(..., 1) normal channel -> (..., 4) with zero shear channels."""
    return torch.cat([torch.zeros_like(v1).expand(*v1.shape[:-1], NORMAL_CHANNEL), v1], dim=-1)


class _TafoChunk(nn.Module):
    def __init__(self, net: TaFoNet):
        super().__init__()
        self.net = net

    def forward(self, tactile, obj_pose, target, mask):
        pred, _ = self.net(self.net.condition(tactile, obj_pose, target, mask))
        out = self.net.decode(pred)
        return out["tactile"], out["force"]

"""The contact policy (paper Sec. 4.1, Appx. A.3.2): a flow-matching model of the contact hand pose
``X_1 = (A_hand (16), R_wrist (6-D), T_wrist (3))`` given the object point cloud D and the target pose.

PointNet++ encodes the canonical point cloud (centred on the object, rotated by its yaw) into a feature;
with the target (relative to the object) and the flow time it forms the condition, which FiLM injects
after every hidden layer of an MLP on ``X_t`` (widths ``ContactConfig.mlp_widths``; the paper's
128-128-512-1024-1024). The output is the velocity (25,) in normalised canonical units.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from .configs import ContactConfig
from .features import CONTACT_OUT_DIM, contact_decode, contact_fields
from .flow import FlowNet
from .layers import FiLM, FourierTime
from .normalize import Normalizer
from .pointnet2 import PointNet2Encoder, farthest_point_sample


class ContactPolicy(FlowNet):
    """``velocity(x_t (B, 25), t (B,), ctx)``; ``ctx`` = (point-cloud feature, target) from :meth:`encode`."""

    def __init__(self, cfg: ContactConfig):
        super().__init__()
        self.cfg = cfg
        self.sample_shape = (CONTACT_OUT_DIM,)
        self.norm = Normalizer({"target": (3,), "x1": (CONTACT_OUT_DIM,)})
        self.pointnet = PointNet2Encoder(cfg.sa, cfg.global_widths)
        self.target_emb = nn.Sequential(nn.Linear(3, cfg.time_dim), nn.SiLU(), nn.Linear(cfg.time_dim, cfg.time_dim))
        self.time_emb = FourierTime(cfg.time_dim)
        cond_dim = self.pointnet.out_dim + 2 * cfg.time_dim
        self.inp = nn.Linear(CONTACT_OUT_DIM, cfg.mlp_widths[0])
        self.hidden = nn.ModuleList()
        self.films = nn.ModuleList([FiLM(cond_dim, cfg.mlp_widths[0])])
        for a, b in zip(cfg.mlp_widths[:-1], cfg.mlp_widths[1:], strict=True):
            self.hidden.append(nn.Linear(a, b))
            self.films.append(FiLM(cond_dim, b))
        self.act = nn.SiLU()
        self.out = nn.Linear(cfg.mlp_widths[-1], CONTACT_OUT_DIM)

    def encode(self, cond: dict[str, torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
        """``cond``: ``points`` (B, num_points, 3) canonical metres, ``target`` (B, 3) normalised."""
        return self.pointnet(cond["points"]), self.target_emb(cond["target"])

    def velocity(self, x_t, t, ctx):
        feat, tgt = ctx
        c = torch.cat([feat, tgt, self.time_emb(t)], dim=-1)
        h = self.act(self.films[0](self.inp(x_t), c))
        for layer, film in zip(self.hidden, self.films[1:], strict=True):
            h = self.act(film(layer(h), c))
        return self.out(h)

    # ------------------------------------------------------------------ data
    def prepare(self, batch: dict[str, torch.Tensor], generator: torch.Generator | None = None,
                train: bool = True) -> tuple[dict[str, torch.Tensor], torch.Tensor | None]:
        """A batch of episode arrays -> (normalised condition, normalised X_1 or None). In training the
        cloud is a random subset of ``num_points`` points, at inference the farthest-point subset."""
        f = contact_fields(batch)
        pts = subsample_points(f["points"], self.cfg.num_points, generator if train else None)
        cond = {"points": pts, "target": self.norm.norm("target", f["target"])}
        x1 = self.norm.norm("x1", f["x1"]) if "x1" in f else None
        return cond, x1

    def loss(self, batch, generator=None):
        cond, x1 = self.prepare(batch, generator)
        return self.flow_loss(x1, cond, generator=generator)

    # ------------------------------------------------------------------ inference
    @torch.inference_mode()
    def predict(self, point_cloud, obj_pose, target, steps: int | None = None, num_samples: int = 1,
                seed: int | None = None) -> np.ndarray:
        """Contact hand poses in the table frame.

        ``point_cloud`` (N, 3) or (B, N, 3) m, ``obj_pose`` (3,) or (B, 3) = (x, y, yaw) at contact time,
        ``target`` (3,) or (B, 3) goal pose. Returns (B, num_samples, 25) = (A_hand rad, R_wrist 6-D,
        T_wrist m) per sample; ``steps`` defaults to ``cfg.sample_steps``."""
        pc = _batch(point_cloud, 3)
        b = pc.shape[0]
        batch = {"ep.point_cloud": pc, "ep.obj_init": _batch(obj_pose, 2).expand(b, 3),
                 "ep.target": _batch(target, 2).expand(b, 3)}
        batch = {k: v.repeat_interleave(num_samples, 0) for k, v in batch.items()}
        cond, _ = self.prepare(batch, train=False)
        gen = torch.Generator().manual_seed(seed) if seed is not None else None
        x = self.sample(cond, steps or self.cfg.sample_steps, generator=gen)
        origin, yaw = batch["ep.obj_init"][:, :2], batch["ep.obj_init"][:, 2]
        out = contact_decode(self.norm.denorm("x1", x), origin, yaw)
        return out.reshape(b, num_samples, CONTACT_OUT_DIM).numpy()


def subsample_points(points: torch.Tensor, n: int, generator: torch.Generator | None) -> torch.Tensor:
    """(B, N, 3) -> (B, n, 3): a random subset (with ``generator``) or the farthest-point subset."""
    b, total, _ = points.shape
    if n >= total:
        return points
    if generator is not None:
        idx = torch.rand(b, total, generator=generator).argsort(dim=1)[:, :n]
    else:
        idx = farthest_point_sample(points, n)
    return torch.gather(points, 1, idx.unsqueeze(-1).expand(-1, -1, 3))


def _batch(x, dims: int) -> torch.Tensor:
    t = torch.as_tensor(np.asarray(x), dtype=torch.float32)
    return t.unsqueeze(0) if t.dim() == dims - 1 else t

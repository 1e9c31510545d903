"""Distributed data parallel plumbing: one process per device, launched by ``torchrun``.

``torchrun --nproc-per-node N -m dexmove_app.cli.main train ...`` sets ``RANK``, ``WORLD_SIZE``,
``LOCAL_RANK`` and the rendezvous address; :func:`setup` then joins the process group (``gloo`` on CPU,
``nccl`` on CUDA). Without those variables training runs in one process and nothing here is used.
Multi-node is the same with ``--nnodes`` / ``--rdzv-endpoint``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import torch
import torch.distributed as dist


@dataclass(frozen=True)
class DistContext:
    rank: int = 0
    world_size: int = 1
    local_rank: int = 0
    device: torch.device = torch.device("cpu")

    @property
    def is_main(self) -> bool:
        return self.rank == 0

    @property
    def distributed(self) -> bool:
        return self.world_size > 1 or dist.is_initialized()

    def all_mean(self, value: float) -> float:
        """The mean of ``value`` over ranks (identity without DDP)."""
        if not dist.is_initialized():
            return value
        t = torch.tensor([value], dtype=torch.float64, device=self.device)
        dist.all_reduce(t)
        return float(t.item()) / dist.get_world_size()

    def barrier(self) -> None:
        if dist.is_initialized():
            dist.barrier()


def setup(device: str = "cpu") -> DistContext:
    """Join the process group if launched by torchrun (or already initialised); pick the device."""
    env = os.environ
    if not dist.is_initialized() and "RANK" in env and "WORLD_SIZE" in env:
        backend = "nccl" if device.startswith("cuda") else "gloo"
        dist.init_process_group(backend=backend)
    if dist.is_initialized():
        rank, world = dist.get_rank(), dist.get_world_size()
        local = int(env.get("LOCAL_RANK", rank))
    else:
        rank, world, local = 0, 1, 0
    if device.startswith("cuda"):
        dev = torch.device(f"cuda:{local}" if device == "cuda" else device)
        torch.cuda.set_device(dev)
    else:
        dev = torch.device(device)
    return DistContext(rank, world, local, dev)


def teardown(ctx: DistContext) -> None:
    """Leave the process group (no barrier: after an error on one rank the others must not wait)."""
    if dist.is_initialized():
        dist.destroy_process_group()

"""The training loop shared by the three networks: AdamW with warm-up + cosine decay, gradient clipping,
EMA weights, a fixed validation set, periodic checkpoints, ``--resume`` and DDP.

Phases: ``steps`` optimisation steps on the network's own loss (flow matching for the two policies,
eq. 11 for TaFo-Net), then, for the flow networks, ``reflow_steps`` of ReFlow: a frozen copy of the EMA
model (the teacher) maps fresh noise to samples with ``teacher_steps`` Euler steps, and the student is
fine-tuned on the straight paths between these pairs, so ``sample_steps`` (10) Euler steps suffice.

Everything is seeded from ``TrainConfig.seed`` (and the rank). A resumed run restores weights, EMA,
optimiser state and step; the data order after a resume is reshuffled from (seed, step), so a resumed
run is reproducible but not identical to an uninterrupted one.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import logging
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn
from torch import nn

from hardware.errors import ConfigError

from ..data.windows import WindowReader
from ..nets.checkpoint import (
    META,
    TRAIN_META,
    build_net,
    load_train_state,
    load_weights,
    read_meta,
    save_checkpoint,
    save_train_state,
)
from ..nets.configs import NetConfig, config_from_dict, config_to_dict, preset
from ..nets.flow import EMA, FlowNet, reflow_pairs
from ..nets.normalize import StatsAccumulator
from .ddp import DistContext, setup, teardown
from .specs import dataset_fingerprint, window_spec

logger = logging.getLogger(__name__)


class _LossModule(nn.Module):
    """Wraps a network so that DDP sees the loss computation as one ``forward``."""

    def __init__(self, net: nn.Module):
        super().__init__()
        self.net = net

    def forward(self, batch, generator=None, pairs=None, cond_x=None):
        if pairs is not None:
            cond, _ = self.net.prepare(batch)
            x0, x1 = pairs
            return self.net.flow_loss(x1, cond, x0=x0, generator=generator)
        return self.net.loss(batch, generator)


def to_torch(batch: dict[str, np.ndarray], device: torch.device) -> dict[str, torch.Tensor]:
    out = {}
    for k, v in batch.items():
        t = torch.from_numpy(np.ascontiguousarray(v))
        if t.dtype in (torch.float16, torch.float64):
            t = t.float()
        out[k] = t.to(device)
    return out


def fit_normalizer(network: str, net: nn.Module, reader: WindowReader, batches: int) -> dict[str, Any]:
    """Per-dimension mean/std of every normalised field over ``batches`` training batches."""
    from ..nets import features  # lazy: torch loads only with a network

    acc = StatsAccumulator()
    for i, b in enumerate(reader.batches()):
        if i >= batches:
            break
        tb = to_torch(b, torch.device("cpu"))
        if network == "policy":
            f = features.policy_fields(tb, net.cfg.uses_command)
            acc.add("hist", f["hist"], 1)
            acc.add("target", f["target"], 1)
            acc.add("force_plan", f["force_plan"], 1)
            acc.add("x1", f["x1"], 2)
        elif network == "tafonet":
            f = features.tafo_fields(tb)
            acc.add("obj", f["obj"], 1)
            acc.add("target", f["target"], 1)
        else:
            f = features.contact_fields(tb)
            acc.add("target", f["target"], 1)
            acc.add("x1", f["x1"], 1)
    stats = acc.result()
    net.norm.set_stats(stats)
    return {k: {"mean": m.tolist(), "std": s.tolist()} for k, (m, s) in stats.items()}


def lr_at(step: int, total: int, base: float, warmup: int) -> float:
    if step < warmup:
        return base * (step + 1) / warmup
    frac = (step - warmup) / max(1, total - warmup)
    return base * (0.1 + 0.9 * 0.5 * (1 + math.cos(math.pi * min(1.0, frac))))


def train(network: str, data: list[str | Path], out: str | Path, config: str = "small",
          steps: int | None = None, reflow_steps: int | None = None, resume: bool = False,
          overrides: dict[str, Any] | None = None, device: str = "cpu", threads: int | None = None,
          progress: bool = True, log=None, variant: dict[str, Any] | None = None,
          init: str | Path | None = None) -> dict[str, Any]:
    """Train ``network`` on the stores ``data`` into the checkpoint directory ``out``; returns a summary
    (steps, seconds, final validation losses). ``variant`` overrides network fields (the TaFo-Net
    ablations ``{"cross_finger": False}``, ``{"use_shear": False}``). ``init``: fine-tune - start from
    that checkpoint's weights (its network config; ``variant`` must agree with it) instead of fresh ones;
    the normalisation is fitted on ``data`` (a checkpoint's statistics can be far narrower than new data:
    a dimension nearly constant in its training set), the optimiser, schedule and step count start anew. See the module docstring."""
    out = Path(out)
    torch.set_flush_denormal(True)  # denormal optimiser moments slow CPU arithmetic by orders of magnitude
    if threads:
        torch.set_num_threads(threads)
    ctx = setup(device)
    try:
        return _train(network, [Path(d) for d in data], out, config, steps, reflow_steps, resume,
                      overrides or {}, variant or {}, ctx, progress, log, Path(init) if init else None)
    finally:
        teardown(ctx)


def _plain(v):
    return list(v) if isinstance(v, tuple | list) else v


def _resolve_config(network, out, config, steps, reflow_steps, resume, overrides, variant,
                    init: Path | None = None) -> NetConfig:
    if init is not None and resume:
        raise ConfigError(f"{out}: --init starts a new run from {init}; --resume continues {out}: pass one of them")
    if resume or init is not None:
        src = out if resume else init
        if init is not None and (out / META).exists():
            raise ConfigError(f"{out}: a checkpoint already exists here; choose another --out to fine-tune {init}")
        meta = read_meta(src)
        if meta["network"] != network:
            verb = "resume" if resume else "fine-tune"
            raise ConfigError(f"{src}: holds a {meta['network']!r} checkpoint, cannot {verb} it as {network!r}")
        cfg = config_from_dict(network, meta["config"], where=f"{src / META}: config")
    else:
        if (out / META).exists():
            raise ConfigError(f"{out}: a checkpoint already exists here; pass --resume to continue it or "
                              f"choose another --out")
        cfg = preset(network, config)
    d = config_to_dict(cfg)
    clash = {k: (d.get(k), v) for k, v in variant.items() if _plain(d.get(k)) != _plain(v)}
    if clash and init is not None:
        raise ConfigError(f"{init}: fine-tuning keeps the checkpoint's network; these fields differ from it "
                          f"(checkpoint, requested): {clash}")
    if clash and resume:
        raise ConfigError(f"{out}: the checkpoint is not the {variant} variant; resume without --variant")
    d.update(variant)
    train_over = {k: v for k, v in overrides.items() if v is not None}
    if steps is not None:
        train_over["steps"] = steps
    if reflow_steps is not None:
        train_over["reflow_steps"] = reflow_steps
    d["train"].update(train_over)
    return config_from_dict(network, d, where="train options")


def _train(network, data, out, config, steps, reflow_steps, resume, overrides, variant, ctx: DistContext,
           progress, log, init: Path | None = None):
    cfg = _resolve_config(network, out, config, steps, reflow_steps, resume, overrides, variant, init)
    init_sha = read_meta(init).get("weights_sha256") if init is not None else None
    tc = cfg.train
    spec = window_spec(network, cfg)
    fingerprint = dataset_fingerprint(data)
    torch.manual_seed(tc.seed + ctx.rank)
    net = build_net(network, cfg).to(ctx.device)
    opt = torch.optim.AdamW(net.parameters(), lr=tc.lr, weight_decay=tc.weight_decay)
    train_reader = WindowReader(data, spec, tc.batch_size, "train", seed=tc.seed + 1000 * ctx.rank,
                                shuffle_buffer=tc.shuffle_buffer, rank=ctx.rank, world_size=ctx.world_size)
    val_reader = WindowReader(data, spec, tc.batch_size, "val", seed=tc.seed + 7, shuffle_buffer=tc.shuffle_buffer)
    history: list[dict[str, Any]] = []
    start = 0
    if resume:
        meta = read_meta(out)
        if meta.get("dataset") != fingerprint:
            raise ConfigError(f"{out}: the checkpoint was trained on other data ({meta.get('dataset')}); resume "
                              f"with the same --data or choose another --out")
        state = load_train_state(out, net, opt)
        start, history = int(state["step"]), list(state.get("history", []))
        ema = EMA(net, tc.ema_decay)
        load_weights(ema.module, out / "weights.safetensors", meta.get("weights_sha256"))
        ema.updates = int(state.get("ema_updates", start))
    else:
        if init is not None:  # fine-tune: the checkpoint's weights, normalised anew on this data
            load_weights(net, init / "weights.safetensors", init_sha)
        norm_reader = WindowReader(data, spec, tc.batch_size, "train", seed=tc.seed + 3,
                                   shuffle_buffer=tc.shuffle_buffer)
        fit_normalizer(network, net, norm_reader, tc.norm_batches)
        ema = EMA(net, tc.ema_decay)
    is_flow = isinstance(net, FlowNet)
    total = tc.steps + (tc.reflow_steps if is_flow else 0)
    lm = _LossModule(net)
    if ctx.world_size > 1:
        lm = nn.parallel.DistributedDataParallel(lm, device_ids=[ctx.device.index] if ctx.device.type == "cuda"
                                                 else None)
    gen = torch.Generator(device=ctx.device).manual_seed(tc.seed * 7919 + ctx.rank + start)
    val_batches = [to_torch(b, ctx.device) for b in val_reader.fixed_batches(tc.val_batches)]
    teacher = None
    t0 = time.monotonic()

    def validate(step: int) -> dict[str, Any]:
        m = ema.module
        vg = torch.Generator(device=ctx.device).manual_seed(12345)
        with torch.no_grad():
            losses = [float(m.loss(b, vg)) for b in val_batches]
            rec = {"step": step, "val_loss": float(np.mean(losses)), "elapsed_s": time.monotonic() - t0}
            if is_flow:
                errs = []
                for b in val_batches:
                    cond, x1 = m.prepare(b)
                    x = m.sample(cond, cfg.sample_steps, generator=vg)
                    errs.append(float(((x - x1) ** 2).mean()))
                rec["val_sample_mse"] = float(np.mean(errs))
            if hasattr(m, "force_errors"):
                fe = [m.force_errors(b) for b in val_batches]
                for k in fe[0]:
                    rec[f"val_{k}"] = float(np.mean([f[k] for f in fe]))
        return rec

    def checkpoint(step: int) -> None:
        if not ctx.is_main:
            return
        prog = {"step": step, "total_steps": total, "history": history[-50:]}
        if init is not None:
            prog["init"] = {"path": str(init), "weights_sha256": init_sha}
        save_train_state(out, net, opt, {"step": step, "ema_updates": ema.updates, "history": history})
        save_checkpoint(out, network, ema.module, cfg, fingerprint, prog)

    bar = _progress(progress and ctx.is_main, network, total, start)
    it = train_reader.batches(start_epoch=start)
    last_loss = float("nan")
    try:
        for step in range(start, total):
            reflow = is_flow and step >= tc.steps
            if reflow and teacher is None:
                teacher = copy.deepcopy(ema.module).eval()
                for p in teacher.parameters():
                    p.requires_grad_(False)
            lr = lr_at(step, tc.steps, tc.lr, tc.warmup_steps) if not reflow else 0.3 * tc.lr
            for g in opt.param_groups:
                g["lr"] = lr
            batch = to_torch(next(it), ctx.device)
            net.train()
            pairs = None
            if reflow:
                cond, _ = teacher.prepare(batch)
                pairs = reflow_pairs(teacher, cond, cfg.teacher_steps, generator=gen)
            loss = lm(batch, gen, pairs)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            nn.utils.clip_grad_norm_(net.parameters(), tc.grad_clip)
            opt.step()
            ema.update(net)
            last_loss = float(loss.detach())
            done = step + 1
            if done % tc.val_every == 0 or done == total:
                rec = validate(done)
                rec["train_loss"] = last_loss
                rec["phase"] = "reflow" if reflow else "main"
                history.append(rec)
                if ctx.is_main:
                    logger.info("%s step %d/%d (%s): train loss %.4g, val loss %.4g", network, done, total,
                                rec["phase"], last_loss, rec["val_loss"])
                if log is not None and ctx.is_main:
                    log(rec)
            if done % tc.ckpt_every == 0 or done == total:
                checkpoint(done)
                if ctx.is_main:
                    logger.info("%s: checkpoint at step %d in %s", network, done, out)
            if bar is not None:
                bar.update(done, last_loss, history[-1] if history else None, reflow)
    finally:
        if bar is not None:
            bar.close()
    ctx.barrier()
    final = history[-1] if history else {}
    return {"network": network, "out": str(out), "steps": total, "seconds": time.monotonic() - t0,
            "final": final, "history": history, "config": dataclasses.asdict(cfg)["train"],
            "train_episodes": train_reader.num_episodes, "val_episodes": val_reader.num_episodes,
            "rank": ctx.rank, "world_size": ctx.world_size,
            "param_checksum": float(sum(p.detach().double().sum() for p in net.parameters()))}


class _progress:
    """A rich progress bar on stderr (or nothing)."""

    def __new__(cls, enabled: bool, network: str, total: int, start: int):
        if not enabled:
            return None
        return super().__new__(cls)

    def __init__(self, enabled, network, total, start):

        self.p = Progress(TextColumn(f"train {network}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                          TextColumn("{task.fields[info]}"), console=Console(stderr=True), transient=False)
        self.p.start()
        self.task = self.p.add_task("train", total=total, completed=start, info="")

    def update(self, done, loss, last_val, reflow):
        info = f"loss {loss:.4f}"
        if last_val:
            info += f"  val {last_val['val_loss']:.4f}"
        if reflow:
            info += "  [reflow]"
        self.p.update(self.task, completed=done, info=info)

    def close(self):
        self.p.stop()


def summary_json(summary: dict[str, Any]) -> str:
    return json.dumps({k: v for k, v in summary.items() if k != "history"}, indent=2)


__all__ = ["train", "fit_normalizer", "lr_at", "TRAIN_META"]

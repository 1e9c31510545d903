"""Typed configurations of the three networks and their training, with the ``small`` and ``paper`` presets.

``small`` is sized for this project's 2-core CPU (trains in <= 30 min, one action chunk in <= 10 ms);
``paper`` keeps the sizes the paper states (Appx. A.3.2: MLP 128-128-512-1024-1024, a 1024-d PointNet++
feature, batch 128, lr 1e-4; A.3.3: batch 2048, 200k iterations then 20k ReFlow) and reasonable choices
where it states none (widths and depths of the Transformers).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Literal

from hardware.errors import ConfigError, RegistryError

NetName = Literal["contact", "tafonet", "policy"]
NET_NAMES: tuple[str, ...] = ("contact", "tafonet", "policy")


@dataclass
class TrainConfig:
    """Optimisation settings shared by the three trainers."""

    steps: int = 6000
    """flow-matching (or reconstruction) optimisation steps"""
    reflow_steps: int = 600
    """ReFlow fine-tuning steps after ``steps`` (flow networks only; 0 skips ReFlow)"""
    batch_size: int = 128
    lr: float = 1e-3
    weight_decay: float = 1e-4
    warmup_steps: int = 200
    grad_clip: float = 1.0
    ema_decay: float = 0.999
    val_every: int = 500
    """steps between validation losses"""
    ckpt_every: int = 1000
    """steps between checkpoints (one is always written at the end)"""
    val_batches: int = 8
    """validation batches per evaluation (a fixed set)"""
    norm_batches: int = 32
    """training batches scanned to fit the normalisation statistics"""
    shuffle_buffer: int = 8192
    """windows held in the reader's shuffle buffer"""
    seed: int = 0


@dataclass
class SetAbstractionConfig:
    """One PointNet++ set-abstraction level."""

    npoint: int
    """centroids chosen by farthest-point sampling"""
    radius_m: float
    """ball-query radius (m, canonical object frame)"""
    nsample: int
    """neighbours per ball"""
    widths: tuple[int, ...]
    """shared-MLP widths"""


@dataclass
class ContactConfig:
    """Contact policy (Sec. 4.1, A.3.2): PointNet++ feature + target, FiLM into an MLP on X_t."""

    num_points: int = 256
    """points drawn from the stored cloud (random subset in training, farthest-point at inference)"""
    sa: tuple[SetAbstractionConfig, ...] = (
        SetAbstractionConfig(64, 0.04, 16, (32, 32, 64)),
        SetAbstractionConfig(16, 0.08, 16, (64, 64, 128)),
    )
    global_widths: tuple[int, ...] = (128, 256)
    """global set-abstraction MLP; its last width is the point-cloud feature size"""
    mlp_widths: tuple[int, ...] = (128, 128, 256, 256)
    time_dim: int = 64
    sample_steps: int = 10
    teacher_steps: int = 20
    """Euler steps of the teacher that makes ReFlow pairs"""
    train: TrainConfig = field(default_factory=lambda: TrainConfig(steps=4000, reflow_steps=400, batch_size=64))


@dataclass
class PolicyConfig:
    """DexMove-Policy (Sec. 4.2, A.3.3): Transformer encoder memory + FiLM-fused decoder queries."""

    t_p: int = 5
    t_f: int = 5
    d_model: int = 64
    heads: int = 4
    enc_layers: int = 2
    dec_layers: int = 2
    ff_mult: int = 2
    dropout: float = 0.0
    sample_steps: int = 10
    teacher_steps: int = 20
    """Euler steps of the teacher that makes ReFlow pairs (paper config: 50)"""
    future_source: str = "plan"
    """What X_1's A_hand, R_wrist, T_wrist are: ``plan`` - the synthesis plan (the commands that produced
    the measured motion, so executing a prediction reproduces it instead of lagging behind it; trains on
    synthesis episodes only) or ``measured`` - the measured future states (eq. 10 literally; synthesis and
    simulated demonstrations). P_hand is always the measured one."""
    command_input: bool = False
    """With ``future_source="plan"``: every history frame also carries the command's offset from the
    measurement (A_hand, T_wrist, R_wrist: 25 values). X_1 is made of command increments, and without
    this input a command that drifted from the hand is invisible. Off by default (``docs/networks.md``)."""
    train: TrainConfig = field(default_factory=TrainConfig)

    @property
    def uses_command(self) -> bool:
        """The history features include the command offset (``command_input`` with plan futures)."""
        return self.command_input and self.future_source == "plan"

    def __post_init__(self) -> None:
        if self.future_source not in ("plan", "measured"):
            raise ValueError(f"PolicyConfig.future_source must be 'plan' or 'measured', got {self.future_source!r}")


@dataclass
class TafoConfig:
    """TaFo-Net (Sec. 4.3): per-finger marker encoder, cross-finger and finger-wise causal temporal attention."""

    t_p: int = 5
    t_f: int = 5
    d_model: int = 48
    heads: int = 4
    marker_layers: int = 1
    cross_layers: int = 1
    temporal_layers: int = 2
    ff_mult: int = 2
    cross_finger: bool = True
    """ablation "w/o Cross-Finger": False removes the cross-finger attention blocks"""
    use_shear: bool = True
    """ablation "w/o Shear Force": False keeps only the normal channel of V (input and output)"""
    drop_time: float = 0.1
    """training only: probability that a history frame is replaced by the mask token"""
    drop_finger: float = 0.1
    """training only: probability that a finger's token is masked at a frame"""
    drop_marker: float = 0.1
    """training only: probability that a marker is masked"""
    channel_weights: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0)
    """weights of V's channels (shear dir x, y, shear magnitude, normal) in eq. (11); all 1 is the paper's
    loss. The shear-direction channels are unit vectors that flip to (0, 0) below ``min_shear`` and
    dominate the unweighted loss; raising the normal weight emphasises what G is extracted from."""
    train: TrainConfig = field(default_factory=lambda: TrainConfig(steps=4000, reflow_steps=0))


NetConfig = ContactConfig | PolicyConfig | TafoConfig
CONFIG_TYPES: dict[str, type] = {"contact": ContactConfig, "tafonet": TafoConfig, "policy": PolicyConfig}


def _paper(net: str) -> NetConfig:
    paper_train = TrainConfig(steps=200_000, reflow_steps=20_000, batch_size=2048, lr=1e-4, warmup_steps=2000,
                              val_every=5000, ckpt_every=10_000, shuffle_buffer=65_536)
    if net == "contact":
        return ContactConfig(
            num_points=1024,
            sa=(SetAbstractionConfig(512, 0.02, 32, (64, 64, 128)), SetAbstractionConfig(128, 0.04, 64, (128, 128, 256))),
            global_widths=(256, 512, 1024), mlp_widths=(128, 128, 512, 1024, 1024), time_dim=128, teacher_steps=50,
            train=TrainConfig(steps=1_300_000, reflow_steps=20_000, batch_size=128, lr=1e-4, warmup_steps=2000,
                              val_every=5000, ckpt_every=10_000, shuffle_buffer=65_536))
    if net == "policy":
        return PolicyConfig(d_model=256, heads=8, enc_layers=4, dec_layers=4, ff_mult=4, dropout=0.1, teacher_steps=50,
                            train=paper_train)
    return TafoConfig(d_model=128, heads=4, marker_layers=2, cross_layers=2, temporal_layers=4, ff_mult=4,
                      train=dataclasses.replace(paper_train, reflow_steps=0))


PRESETS = ("small", "paper")


def preset(net: str, name: str) -> NetConfig:
    """The ``name`` preset (``small`` or ``paper``) of network ``net``."""
    if net not in CONFIG_TYPES:
        raise RegistryError(f"unknown network {net!r}; known: {list(NET_NAMES)}")
    if name == "small":
        return CONFIG_TYPES[net]()
    if name == "paper":
        return _paper(net)
    raise RegistryError(f"unknown config preset {name!r} for {net}; known: {list(PRESETS)}")


MAX_WIDTH = 4096
"""Largest layer width, model dimension, point count or feature size a checkpoint may ask for."""
MAX_LAYERS = 32
MAX_HEADS = 64
MAX_FRAMES = 64
"""Largest T_p or T_f."""
MAX_STEPS = 1000
"""Largest number of ODE sampling steps."""
MAX_TRAIN_STEPS = 10_000_000


def validate_net_config(cfg: NetConfig, where: str = "config") -> None:
    """ConfigError naming the field when a size is not a positive integer within its bound, a rate is not in
    [0, 1], a width does not split into the heads, or a number is not finite: checked before a network of
    that size is allocated (a hostile ``checkpoint.json`` could otherwise ask for terabytes)."""
    problems: list[str] = []

    def count(name: str, value: Any, hi: int, lo: int = 1) -> None:
        if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
            problems.append(f"{name} must be an integer in [{lo}, {hi}], got {value!r}")

    def rate(name: str, value: Any, hi: float = 1.0) -> None:
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or not 0 <= value <= hi:
            problems.append(f"{name} must be a number in [0, {hi}], got {value!r}")

    def widths(name: str, values: Any) -> None:
        if not isinstance(values, tuple) or not values or len(values) > MAX_LAYERS:
            problems.append(f"{name} must be 1 to {MAX_LAYERS} widths, got {values!r}")
            return
        for i, w in enumerate(values):
            count(f"{name}[{i}]", w, MAX_WIDTH)

    if isinstance(cfg, ContactConfig):
        count("num_points", cfg.num_points, 8192)
        if not isinstance(cfg.sa, tuple) or not 1 <= len(cfg.sa) <= 4:
            problems.append(f"sa must hold 1 to 4 set-abstraction levels, got {len(cfg.sa) if isinstance(cfg.sa, tuple) else cfg.sa!r}")
        else:
            for i, level in enumerate(cfg.sa):
                count(f"sa[{i}].npoint", level.npoint, 8192)
                count(f"sa[{i}].nsample", level.nsample, 1024)
                widths(f"sa[{i}].widths", level.widths)
                if isinstance(level.radius_m, bool) or not isinstance(level.radius_m, int | float) \
                        or not math.isfinite(level.radius_m) or not 0 < level.radius_m <= 1.0:
                    problems.append(f"sa[{i}].radius_m must be in (0, 1] m, got {level.radius_m!r}")
        widths("global_widths", cfg.global_widths)
        widths("mlp_widths", cfg.mlp_widths)
        count("time_dim", cfg.time_dim, MAX_WIDTH)
    else:
        count("t_p", cfg.t_p, MAX_FRAMES)
        count("t_f", cfg.t_f, MAX_FRAMES)
        count("d_model", cfg.d_model, MAX_WIDTH)
        count("heads", cfg.heads, MAX_HEADS)
        count("ff_mult", cfg.ff_mult, 16)
        if isinstance(cfg.d_model, int) and isinstance(cfg.heads, int) and cfg.heads > 0 and cfg.d_model % cfg.heads:
            problems.append(f"d_model {cfg.d_model} must be divisible by heads {cfg.heads}")
    if isinstance(cfg, PolicyConfig):
        count("enc_layers", cfg.enc_layers, MAX_LAYERS)
        count("dec_layers", cfg.dec_layers, MAX_LAYERS)
        rate("dropout", cfg.dropout, 0.9)
    if isinstance(cfg, TafoConfig):
        for name in ("marker_layers", "cross_layers", "temporal_layers"):
            count(name, getattr(cfg, name), MAX_LAYERS, lo=0 if name == "cross_layers" else 1)
        for name in ("drop_time", "drop_finger", "drop_marker"):
            rate(name, getattr(cfg, name))
        if not isinstance(cfg.channel_weights, tuple) or len(cfg.channel_weights) != 4:
            problems.append(f"channel_weights must be 4 numbers, got {cfg.channel_weights!r}")
        else:
            for i, w in enumerate(cfg.channel_weights):
                rate(f"channel_weights[{i}]", w, 1e3)
    if not isinstance(cfg, TafoConfig):
        count("sample_steps", cfg.sample_steps, MAX_STEPS)
        count("teacher_steps", cfg.teacher_steps, MAX_STEPS)
    tc = cfg.train
    count("train.steps", tc.steps, MAX_TRAIN_STEPS, lo=0)
    count("train.reflow_steps", tc.reflow_steps, MAX_TRAIN_STEPS, lo=0)
    count("train.batch_size", tc.batch_size, 65_536)
    for name in ("lr", "weight_decay", "grad_clip"):
        rate(f"train.{name}", getattr(tc, name), 1e3)
    rate("train.ema_decay", tc.ema_decay)
    if problems:
        raise ConfigError(f"{where}: " + "; ".join(problems))


def config_to_dict(cfg: NetConfig) -> dict[str, Any]:
    return dataclasses.asdict(cfg)


def config_from_dict(net: str, data: dict[str, Any], where: str = "config") -> NetConfig:
    """Rebuild a config from :func:`config_to_dict` output; unknown or mistyped fields are ConfigErrors."""
    if net not in CONFIG_TYPES:
        raise ConfigError(f"{where}: unknown network {net!r}; known: {list(NET_NAMES)}")
    try:
        return _build(CONFIG_TYPES[net], data, where)
    except ValueError as e:  # a config class's own check
        raise ConfigError(f"{where}: {e}") from e


def _build(cls: type, data: Any, where: str):
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected a mapping for {cls.__name__}, got {type(data).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(f"{where}: unknown field(s) {unknown} for {cls.__name__}; known: {sorted(fields)}")
    kwargs = {}
    default = cls() if cls is not SetAbstractionConfig else None
    for name, value in data.items():
        ref = getattr(default, name) if default is not None else None
        if name == "train":
            kwargs[name] = _build(TrainConfig, value, f"{where}.train")
        elif name == "sa":
            kwargs[name] = tuple(_build(SetAbstractionConfig, v, f"{where}.sa[{i}]") for i, v in enumerate(value))
        elif isinstance(value, list):
            kwargs[name] = tuple(value)
        elif ref is not None and isinstance(ref, bool) and not isinstance(value, bool):
            raise ConfigError(f"{where}.{name}: expected true/false, got {value!r}")
        elif ref is not None and isinstance(ref, int | float) and not isinstance(ref, bool) \
                and (not isinstance(value, int | float) or isinstance(value, bool)):
            raise ConfigError(f"{where}.{name}: expected a number, got {value!r}")
        else:
            kwargs[name] = value
    try:
        return cls(**kwargs)
    except TypeError as e:
        raise ConfigError(f"{where}: {e}") from e

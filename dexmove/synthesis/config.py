"""Configuration of trajectory synthesis (paper Sec. 3.1), one dataclass per stage, and presets.

Defaults are sized for a 2-core CPU (a few dozen contact candidates per object instance, a 0.3 m
feasible-direction test); :data:`PRESETS` ``"paper"`` has the paper's sizes (1,024 candidates per
instance, a 50 cm direction test). Every field carries its unit. :meth:`SynthConfig.to_dict` is what
the dataset stores (and hashes): resuming with other settings is refused.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, is_dataclass, replace
from typing import Any

from hardware.errors import ConfigError, RegistryError

from ..hand_model.ik import TrajectoryIKConfig


@dataclass(frozen=True)
class ObjectSourceConfig:
    """Where object instances come from (Sec. 3.1.1: objects randomly scaled and rotated)."""

    scene: str | None = "default"
    """Builtin scene name or YAML path whose objects are drawn; None: procedural objects only."""
    procedural_fraction: float = 0.4
    """Probability that a unit draws a procedural object (box, cylinder, brick stack) instead."""
    procedural_pool: int = 0
    """0: a fresh procedural object per unit; K > 0: draw from K fixed procedural prototypes."""
    scale_range: tuple[float, float] = (0.8, 1.2)
    """Uniform scale factor of scene objects (mass scales with its cube)."""
    aspect_jitter: float = 0.1
    """Extra independent per-axis scale jitter (fraction) of boxes and cylinders."""


@dataclass(frozen=True)
class ContactConfig:
    """Contact establishment, eq. (1)-(2)."""

    candidates: int = 24
    """Candidate wrist poses sampled per object instance (paper: 1,024-2,048)."""
    keep: int = 3
    """Valid contacts carried on to the direction test (the most fingers in contact first)."""
    min_fingers: int = 2
    """Fingers that must touch the object for a contact to count."""
    reach_m: float = 0.03
    """A finger whose tip starts farther than this from the surface stays free (not in contact)."""
    direction_noise_std: float = 0.15
    """Std of epsilon added to the unit displacement d (d_hat = d + epsilon), per component."""
    w_pinch: float = 0.01
    """Weight of L_region (fingertip direction d_TIP aligned with d_hat) against the FK error."""
    ik_iterations: int = 40
    tol_m: float = 0.002
    """A contact is valid only if every contact fingertip reaches its target within this (m)."""
    standoff_range_m: tuple[float, float] = (0.0, 0.015)
    """Gap between the straight fingertips and the object before the fingers close in (m)."""
    tip_height_range: tuple[float, float] = (0.25, 0.55)
    """Fingertip cap-centre height as a fraction of the object height (mid-height or lower)."""
    min_tip_height_m: float = 0.014
    """Lowest fingertip cap centre above the table (m): r plus a clearance."""
    lateral_fraction: float = 0.45
    """Lateral offset of the hand along the contact face, as a fraction of the face half-width."""
    yaw_jitter_rad: float = 0.3
    tilt_jitter_rad: float = 0.12
    max_penetration_m: float = 0.0015
    """Deeper hand-object, hand-table or hand-hand contacts reject a candidate (m)."""


@dataclass(frozen=True)
class DirectionConfig:
    """Feasible push directions (Sec. 3.1.2), tested by translating the locked hand in MuJoCo."""

    samples: int = 5
    """Planar directions tested per contact, spread over the half-circle facing the contact normals."""
    test_distance_m: float = 0.3
    """Hand displacement of the test (paper: 0.5 m)."""
    speed_m_s: float = 0.2
    min_contact_fraction: float = 0.8
    """Each contact finger must touch the object in at least this fraction of test frames."""
    min_progress: float = 0.6
    """The object must travel at least this fraction of the hand's displacement along the direction."""


@dataclass(frozen=True)
class TargetConfig:
    """Targets, trajectories (eq. 3), the force surrogate (eq. 4) and its augmentation (eq. 5)."""

    targets_per_contact: int = 4
    force_draws: int = 2
    """Force-augmented trajectories per target (eq. 5)."""
    distance_range_m: tuple[float, float] = (0.05, 0.45)
    max_yaw_rad: float = math.pi / 2
    direction_jitter_rad: float = 0.2
    """Target direction = an admissible direction plus uniform jitter within this (rad)."""
    yaw_follows_torque: float = 0.7
    """Probability that the yaw sense follows the yaw drift the direction test observed."""
    yaw_from_drift: float = 0.5
    """Probability that the yaw change is the drift the direction test observed over the target
    distance (x U(0.8, 1.2), clipped to ``max_yaw_rad``) rather than uniform in [0, max_yaw_rad]."""
    peak_speed_m_s: float = 0.2
    """Peak speed of the wrist's path (translation plus rotation about the object centre), m/s; the
    minimum-jerk path peaks at 1.875x its mean speed. Below the arm's 0.25 m/s limit."""
    peak_yaw_rate_rad_s: float = 1.0
    peak_rotation_speed_m_s: float = 0.1
    """Peak speed of the wrist's motion about the object centre (m/s): rotations go slower than
    translations (``docs/synthesis.md``)."""
    settle_frames: int = 8
    """Frames holding the final plan so the object comes to rest."""
    base_depth_m: float = 0.0015
    """Mean planned indentation G of a contact finger (m)."""
    force_sigma_m: float = 0.001
    """sigma of eq. (5): std of the displacement along the contact normal (m)."""
    depth_range_m: tuple[float, float] = (0.0003, 0.004)
    table_margin_m: float = 0.04
    """Start and target footprints stay this far inside the table edges (m)."""


@dataclass(frozen=True)
class ReplayConfig:
    """Open-loop physical validation at 30 Hz and the success threshold (Sec. 5.1)."""

    pos_tol_fraction: float = 0.1
    pos_tol_min_m: float = 0.01
    yaw_tol_fraction: float = 0.1
    yaw_tol_min_rad: float = math.radians(3.0)
    max_tilt_rad: float = 0.35
    """The object may not tip over by more than this (rad)."""
    abort_factor: float = 3.0
    """Stop a replay early (it fails anyway) once the object is off its planned path by more than this
    many times the final tolerance plus 2 cm / 10 deg; only when rejected replays are not kept."""


@dataclass(frozen=True)
class SynthConfig:
    """Everything that determines the episodes of a dataset (with the seed)."""

    objects: ObjectSourceConfig = field(default_factory=ObjectSourceConfig)
    contact: ContactConfig = field(default_factory=ContactConfig)
    directions: DirectionConfig = field(default_factory=DirectionConfig)
    targets: TargetConfig = field(default_factory=TargetConfig)
    ik: TrajectoryIKConfig = field(default_factory=TrajectoryIKConfig)
    replay: ReplayConfig = field(default_factory=ReplayConfig)
    wrist_only: bool = False
    """Appx. A.5.3: finger joints locked after contact; only the wrist moves."""
    keep_rejected: bool = False
    """Store replays that missed the target too (``success`` False)."""
    arm_reach: bool = False
    """Keep only plans the FR3 at its default base can follow (every ``ARM_REACH_STRIDE``-th wrist pose
    within its joint limits and clear of the table; :mod:`hardware.arm_reach`). Off: the floating wrist's
    workspace box only (the datasets shipped so far)."""
    camera_clouds: bool = False
    """Also store ``point_cloud_camera``: the three depth cameras' fused cloud at the episode's start, with
    realistic sensor errors (:mod:`.camera_cloud`; about 0.4-0.7 s per target on this machine)."""

    def __post_init__(self) -> None:
        c, d, t = self.contact, self.directions, self.targets
        checks = [
            (c.candidates >= 1, "contact.candidates", c.candidates, ">= 1"),
            (c.keep >= 1, "contact.keep", c.keep, ">= 1"),
            (1 <= c.min_fingers <= 4, "contact.min_fingers", c.min_fingers, "in 1..4"),
            (d.samples >= 1, "directions.samples", d.samples, ">= 1"),
            (d.test_distance_m > 0, "directions.test_distance_m", d.test_distance_m, "> 0"),
            (0 < t.distance_range_m[0] <= t.distance_range_m[1], "targets.distance_range_m",
             t.distance_range_m, "0 < low <= high"),
            (0 <= t.max_yaw_rad <= math.pi, "targets.max_yaw_rad", t.max_yaw_rad, "in [0, pi]"),
            (t.targets_per_contact >= 1 and t.force_draws >= 1, "targets.targets_per_contact/force_draws",
             (t.targets_per_contact, t.force_draws), ">= 1"),
            (0 <= self.objects.procedural_fraction <= 1, "objects.procedural_fraction",
             self.objects.procedural_fraction, "in [0, 1]"),
            (self.objects.scene is not None or self.objects.procedural_fraction == 1, "objects.scene",
             self.objects.scene, "a scene unless procedural_fraction is 1"),
        ]
        for ok, name, value, want in checks:
            if not ok:
                raise ConfigError(f"synthesis config: {name} = {value!r}, expected {want}")

    def to_dict(self) -> dict[str, Any]:
        """The stored (and hashed) config; ``camera_clouds`` only when on, so datasets made before it keep
        their hash and resume."""
        d = asdict(self)
        if not d["camera_clouds"]:
            del d["camera_clouds"]
        return d

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SynthConfig:
        """Inverse of :meth:`to_dict`; unknown keys are a ConfigError naming them. Fields added since a
        dataset was made get the value that reproduces the old behaviour (see :data:`LEGACY_FIELDS`)."""
        data = {k: dict(v) if isinstance(v, dict) else v for k, v in data.items()}
        for (section, name), fill in LEGACY_FIELDS.items():
            if isinstance(data.get(section), dict) and name not in data[section]:
                data[section][name] = fill(data[section])
        return _from_dict(cls, data, "synthesis config")

    def with_overrides(self, **changes: Any) -> SynthConfig:
        return replace(self, **changes)


def _from_dict(cls, data: dict, where: str):
    known = {f.name: f for f in fields(cls)}
    unknown = sorted(set(data) - set(known))
    if unknown:
        raise ConfigError(f"{where}: unknown keys {unknown}; known: {sorted(known)}")
    kwargs = {}
    for name, value in data.items():
        default = getattr(cls(), name) if name in known else None
        if is_dataclass(default) and isinstance(value, dict):
            kwargs[name] = _from_dict(type(default), value, f"{where}.{name}")
        elif isinstance(value, list):
            kwargs[name] = tuple(value)
        else:
            kwargs[name] = value
    return cls(**kwargs)


LEGACY_FIELDS = {
    ("targets", "peak_rotation_speed_m_s"): lambda t: t.get("peak_speed_m_s", TargetConfig.peak_speed_m_s),
}
"""(section, field) -> the value for configs stored before the field existed (same behaviour as then)."""

PRESETS: dict[str, SynthConfig] = {
    "default": SynthConfig(),
    "paper": SynthConfig(
        contact=ContactConfig(candidates=1024, keep=16),
        directions=DirectionConfig(samples=12, test_distance_m=0.5),
        targets=TargetConfig(targets_per_contact=8, force_draws=4),
    ),
    "tiny": SynthConfig(
        contact=ContactConfig(candidates=8, keep=1),
        directions=DirectionConfig(samples=3, test_distance_m=0.12),
        targets=TargetConfig(targets_per_contact=2, force_draws=1, distance_range_m=(0.05, 0.12),
                             max_yaw_rad=0.3, settle_frames=3),
    ),
}
"""``default`` (sized for this machine), ``paper`` (the paper's sizes), ``tiny`` (tests, smoke runs)."""


def preset(name: str) -> SynthConfig:
    if name not in PRESETS:
        raise RegistryError(f"unknown synthesis preset {name!r}; known: {sorted(PRESETS)}")
    return PRESETS[name]

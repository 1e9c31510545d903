"""Deterministic evaluation trials: an initial pose and a target pose per (seed, object, trial index).

Paper Sec. 5.1: every method faces identical trials. Trial ``i`` of object ``o`` under seed ``k`` is
drawn from its own random stream ``default_rng([k, crc32(o), i])``, so it does not depend on the method,
the friction condition, the number of trials asked for, the other objects evaluated or the number of
workers; it depends on the table (its size) and, with ``clutter=True``, on where the other objects stand
(trials keep clear of them).

A trial is drawn by rejection sampling:

* start ``(x, y)`` uniform on the table, yaw uniform in [-pi, pi); the footprint at least ``margin_m``
  inside the table's edges;
* target at a distance uniform in [``min_distance_m``, ``max_distance_m``] (5-45 cm) in a uniform
  direction, yaw change uniform in [``min_yaw_change_deg``, ``max_yaw_change_deg``] (0-90 deg) with a
  random sign; its footprint on the table with the same margin and its position inside the arm's
  workspace.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass

import numpy as np

from hardware.errors import ConfigError
from hardware.geometry import Pose2D
from hardware.interfaces.arm import WorkspaceBounds
from hardware.scene import Scene
from hardware.scene.polygon import polygon_distance
from hardware.sim.config import FR3_BASE_IN_TABLE_M

__all__ = ["IN_REACH_M", "IN_REACH_RADIUS_M", "REACH_ATTEMPTS_FACTOR", "TrialConfig", "TrialSpec", "generate_trials",
           "split_trials", "trial_for", "trial_scene"]


@dataclass(frozen=True)
class TrialConfig:
    """How trials are drawn (metres, degrees as named)."""

    min_distance_m: float = 0.05
    max_distance_m: float = 0.45
    min_yaw_change_deg: float = 0.0
    max_yaw_change_deg: float = 90.0
    margin_m: float = 0.06
    """Clearance between an object's footprint (start and target) and the table's edges."""
    clutter: bool = False
    """False: the manipulated object alone on the table; True: the scene's other objects stay at their poses."""
    clearance_m: float = 0.03
    """With clutter: smallest gap between the object's footprint (start and target) and any other object's."""
    max_attempts: int = 5000
    """Draws before giving up on a trial; :data:`REACH_ATTEMPTS_FACTOR` times more with ``reach_m`` (a
    small working area rejects most draws of a long object)."""
    reach_m: tuple[float, float, float] | None = None
    """(x, y, radius) (m, table frame): the object's whole outline, at the start and at the target, lies
    within ``radius`` of (x, y); None: the whole table. :data:`IN_REACH_M` is where the simulated FR3 can
    work an object from every side (``--in-reach``)."""

    def __post_init__(self) -> None:
        if not 0 <= self.min_distance_m <= self.max_distance_m:
            raise ConfigError(f"TrialConfig: need 0 <= min_distance_m <= max_distance_m, got "
                              f"{self.min_distance_m}, {self.max_distance_m}")
        if not 0 <= self.min_yaw_change_deg <= self.max_yaw_change_deg <= 180:
            raise ConfigError(f"TrialConfig: need 0 <= min_yaw_change_deg <= max_yaw_change_deg <= 180, got "
                              f"{self.min_yaw_change_deg}, {self.max_yaw_change_deg}")
        if self.reach_m is not None and not (len(self.reach_m) == 3 and all(math.isfinite(v) for v in self.reach_m)
                                              and self.reach_m[2] > 0):
            raise ConfigError(f"TrialConfig.reach_m must be (x, y, radius) in metres with radius > 0, got {self.reach_m}")
        if self.margin_m < 0 or self.clearance_m < 0:
            raise ConfigError(f"TrialConfig: margin_m and clearance_m must be >= 0, got {self.margin_m}, "
                              f"{self.clearance_m}")


@dataclass(frozen=True)
class TrialSpec:
    """One trial: move ``object`` from ``start`` to ``target`` (table frame, m and rad)."""

    object: str
    index: int
    seed: int
    start: Pose2D
    target: Pose2D
    sim_seed: int
    """Seed of the trial's simulated rig (sensor noise streams)."""

    @property
    def key(self) -> str:
        """``object/index``: unique within one evaluation, stable across runs."""
        return f"{self.object}/{self.index}"

    @property
    def distance_m(self) -> float:
        return self.start.distance_to(self.target)

    @property
    def yaw_change_deg(self) -> float:
        """Commanded rotation |omega_target - omega_obj| (deg), in [0, 180]."""
        return abs(math.degrees(self.start.yaw_error_to(self.target)))

    def to_dict(self) -> dict:
        return {"object": self.object, "index": self.index, "seed": self.seed,
                "start": [round(v, 6) for v in self.start.as_array().tolist()],
                "target": [round(v, 6) for v in self.target.as_array().tolist()],
                "distance_m": round(self.distance_m, 5), "yaw_change_deg": round(self.yaw_change_deg, 3),
                "sim_seed": self.sim_seed}


IN_REACH_RADIUS_M = 0.65
"""The reach of an object's outline from the FR3's base (m): the arm holds the hand fingers-down at every
yaw out to 0.75-0.80 m from its base at the heights of a push (``docs/hardware.md``), and the wrist works up
to about 10 cm beyond the object it pushes - on the far side of the object when it pushes it back."""
REACH_ATTEMPTS_FACTOR = 40
"""``TrialConfig.max_attempts`` is multiplied by this under ``reach_m``."""
IN_REACH_M = (FR3_BASE_IN_TABLE_M[0], FR3_BASE_IN_TABLE_M[1], IN_REACH_RADIUS_M)
"""``TrialConfig.reach_m`` of ``dexmove eval --in-reach``: where the simulated FR3 at its default base can
work an object from every side."""


def _in_reach(outline: np.ndarray, reach: tuple[float, float, float]) -> bool:
    """Every point of ``outline`` (N, 2) within ``reach`` = (x, y, radius) (m)."""
    x, y, r = reach
    return bool(np.all(np.hypot(outline[:, 0] - x, outline[:, 1] - y) <= r))


def _inside(scene: Scene, outline: np.ndarray, margin_m: float) -> bool:
    return bool(np.all(np.abs(outline) <= scene.table.half_extents - margin_m))


def trial_for(scene: Scene, object_name: str, index: int, seed: int, config: TrialConfig | None = None,
              workspace: WorkspaceBounds | None = None) -> TrialSpec:
    """Trial ``index`` of ``object_name`` under ``seed`` (see the module docstring)."""
    cfg = config or TrialConfig()
    ws = workspace or WorkspaceBounds()
    obj = scene.object(object_name)
    name = obj.name
    others = [o.footprint() for o in scene.objects if o.name != name] if cfg.clutter else []
    rng = np.random.default_rng([int(seed), zlib.crc32(name.encode()), int(index)])
    hx, hy = scene.table.half_extents

    def free(outline: np.ndarray) -> bool:
        return _inside(scene, outline, cfg.margin_m) and all(
            polygon_distance(outline, o) >= cfg.clearance_m for o in others)

    attempts = cfg.max_attempts * (REACH_ATTEMPTS_FACTOR if cfg.reach_m is not None else 1)
    for _ in range(attempts):
        start = Pose2D(float(rng.uniform(-hx, hx)), float(rng.uniform(-hy, hy)), float(rng.uniform(-math.pi, math.pi)))
        dist = float(rng.uniform(cfg.min_distance_m, cfg.max_distance_m))
        heading = float(rng.uniform(-math.pi, math.pi))
        dyaw = math.radians(float(rng.uniform(cfg.min_yaw_change_deg, cfg.max_yaw_change_deg)))
        dyaw *= 1.0 if rng.random() < 0.5 else -1.0
        yaw_t = math.atan2(math.sin(start.yaw + dyaw), math.cos(start.yaw + dyaw))
        target = Pose2D(start.x + dist * math.cos(heading), start.y + dist * math.sin(heading), yaw_t)
        lo, hi = ws.lower_m, ws.upper_m
        if not (lo[0] <= target.x <= hi[0] and lo[1] <= target.y <= hi[1]):
            continue
        outlines = obj.footprint(start), obj.footprint(target)
        if cfg.reach_m is not None and not all(_in_reach(o, cfg.reach_m) for o in outlines):
            continue
        if all(free(o) for o in outlines):
            sim_seed = int(rng.integers(0, 2**31 - 1))
            return TrialSpec(name, int(index), int(seed), start, target, sim_seed)
    raise ConfigError(
        f"no trial for {name!r} in scene {scene.name!r} after {attempts} attempts: a "
        f"{cfg.min_distance_m:.2f}-{cfg.max_distance_m:.2f} m move with margin {cfg.margin_m} m does not fit on the "
        f"{scene.table.size[0]} x {scene.table.size[1]} m table" + (" among the other objects" if others else "")
        + (f" within {cfg.reach_m[2]} m of ({cfg.reach_m[0]}, {cfg.reach_m[1]})" if cfg.reach_m is not None else ""))


def generate_trials(scene: Scene, objects: list[str] | None, trials: int, seed: int,
                    config: TrialConfig | None = None, workspace: WorkspaceBounds | None = None) -> list[TrialSpec]:
    """``trials`` trials per object (default: every object of ``scene``), ordered by object then index."""
    if trials < 1:
        raise ConfigError(f"trials must be >= 1, got {trials}")
    names = [scene.object(o).name for o in objects] if objects else scene.object_names
    if len(set(names)) != len(names):
        raise ConfigError(f"objects listed twice: {names}")
    return [trial_for(scene, n, i, seed, config, workspace) for n in names for i in range(trials)]


def split_trials(scene: Scene, objects: list[str] | None, total: int, seed: int,
                 config: TrialConfig | None = None, workspace: WorkspaceBounds | None = None,
                 rotate: int = 0) -> list[TrialSpec]:
    """``total`` trials shared out over the objects (default: every object of ``scene``), as the paper's
    tables count them: a cell of 30 trials over six objects is 5 trials each. Object ``k`` of ``n`` gets
    ``total // n`` trials, one more if ``(k - rotate) mod n < total % n`` (``rotate`` lets successive bins
    of a small suite give their left-over trials to different objects); trial ``i`` of an object is :func:`trial_for`
    index ``i``, so a smaller cell's trials are a subset of a larger one's, and identical for every method."""
    if total < 1:
        raise ConfigError(f"trials must be >= 1, got {total}")
    names = [scene.object(o).name for o in objects] if objects else scene.object_names
    if len(set(names)) != len(names):
        raise ConfigError(f"objects listed twice: {names}")
    n = len(names)
    counts = [total // n + (1 if (k - rotate) % n < total % n else 0) for k in range(n)]
    return [trial_for(scene, name, i, seed, config, workspace) for name, c in zip(names, counts, strict=True)
            for i in range(c)]


def trial_scene(scene: Scene, trial: TrialSpec, clutter: bool = False) -> Scene:
    """The scene of one trial: the manipulated object at the trial's start pose, alone on the table (the
    builtin scene keeping only that object) or, with ``clutter``, among the scene's other objects."""
    obj = scene.object(trial.object)
    moved = obj.with_pose(trial.start.x, trial.start.y, math.degrees(trial.start.yaw))
    objects = [moved if o.name == obj.name else o for o in scene.objects] if clutter else [moved]
    return scene.model_copy(update={"objects": objects})

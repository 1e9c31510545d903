"""Scene variants for robustness tests: an uneven support surface made of thin "shim" plates lying loose
on the table under parts of the manipulated object (paper Sec. 5.3, "randomly stacking additional
objects beneath the manipulated items").

What it models: one or two small flat boxes (3-8 mm thick, each side 30-50 % of the object's footprint
extent) placed under random parts of the object's footprint, so the object starts tilted, resting on
the shims and the table, and is pushed over a support with steps. The shims are ordinary scene objects
(box, free joint, mass from a density, their own friction): loose things lying under the object, which
the object can slide off, drag along or tip over, and which the hand may touch. They are named
``shim_<k>`` and tracked like any object.

What it does not model: fixed bumps (the shims can move), soft or curved supports, or objects stacked
more than one level deep.

**Initial contact.** The world builder places every object at its rest height on the bare table, so at
time zero the object overlaps the shims by their thickness; MuJoCo's soft contacts lift it onto them
within about 0.15 s of simulated time (measured: a 0.5 kg book on 3-4 mm shims rises to its resting
height at < 4 cm/s, no bounce), well before any method touches it.

**Validation.** A scene file rejects overlapping footprints, and here overlapping is the point, so the
variant is built with ``model_copy`` (no re-validation) from a validated scene; everything else about
the scene (table, friction patches, the object) is unchanged.

>>> import numpy as np
>>> from hardware.scene import load_scene, resolve_scene
>>> from hardware.geometry import Pose2D
>>> base = load_scene(resolve_scene("default"))
>>> s = uneven_scene(base, "book", Pose2D(0.1, 0.0, 0.3), np.random.default_rng(0))
>>> [o.name for o in s.objects][:2], all(0.003 <= o.size[2] <= 0.008 for o in s.objects[1:])
(['book', 'shim_0'], True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hardware.errors import ConfigError
from hardware.geometry import Pose2D

from .schema import BoxObject, Scene

__all__ = ["ShimConfig", "draw_shims", "uneven_scene"]

SHIM_PREFIX = "shim_"


@dataclass(frozen=True)
class ShimConfig:
    """How shims are drawn (metres, kg/m^3); ranges are (low, high), drawn uniformly."""

    count: tuple[int, int] = (1, 2)
    height_m: tuple[float, float] = (0.003, 0.008)
    side_fraction: tuple[float, float] = (0.3, 0.5)
    """Each side of a shim as a fraction of the footprint's extent along that side."""
    min_side_m: float = 0.015
    offset_fraction: tuple[float, float] = (0.35, 0.75)
    """Shim centre along the segment from the footprint's centre to a random footprint vertex."""
    density_kg_m3: float = 2500.0
    """About glass or stone: a coaster, a tile offcut."""
    friction: float = 0.6

    def __post_init__(self) -> None:
        def rng_ok(lo: float, hi: float, low_bound: float = 0.0) -> bool:
            return low_bound <= lo <= hi

        if not rng_ok(*self.count, 1):
            raise ConfigError(f"ShimConfig.count must be (lo, hi) with 1 <= lo <= hi, got {self.count}")
        if not rng_ok(*self.height_m) or self.height_m[0] <= 0 or self.height_m[1] > 0.03:
            raise ConfigError(f"ShimConfig.height_m must be (lo, hi) with 0 < lo <= hi <= 0.03 m, got {self.height_m}")
        if not rng_ok(*self.side_fraction) or self.side_fraction[0] <= 0 or self.side_fraction[1] > 1:
            raise ConfigError(f"ShimConfig.side_fraction must be in (0, 1], got {self.side_fraction}")
        if not rng_ok(*self.offset_fraction) or self.offset_fraction[1] > 1:
            raise ConfigError(f"ShimConfig.offset_fraction must be in [0, 1], got {self.offset_fraction}")
        if self.min_side_m <= 0 or self.density_kg_m3 <= 0 or self.friction <= 0:
            raise ConfigError(f"ShimConfig: min_side_m, density_kg_m3 and friction must be > 0, got "
                              f"{self.min_side_m}, {self.density_kg_m3}, {self.friction}")


def draw_shims(footprint: np.ndarray, yaw_rad: float, rng: np.random.Generator,
               config: ShimConfig | None = None) -> list[BoxObject]:
    """Shims under parts of ``footprint`` (K, 2), table frame, m, of an object at yaw ``yaw_rad``.

    Shim sides are measured along the object's axes (its footprint's extent in the object frame) and
    each shim is turned by a random +-30 deg relative to the object."""
    cfg = config or ShimConfig()
    fp = np.asarray(footprint, dtype=float).reshape(-1, 2)
    centre = fp.mean(axis=0)
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    local = (fp - centre) @ np.array([[c, -s], [s, c]])  # object axes
    extent = local.max(axis=0) - local.min(axis=0)
    n = int(rng.integers(cfg.count[0], cfg.count[1] + 1))
    shims = []
    for k in range(n):
        vertex = fp[int(rng.integers(len(fp)))]
        at = centre + float(rng.uniform(*cfg.offset_fraction)) * (vertex - centre)
        sx, sy = (max(cfg.min_side_m, float(rng.uniform(*cfg.side_fraction)) * e) for e in extent)
        h = float(rng.uniform(*cfg.height_m))
        yaw = yaw_rad + math.radians(float(rng.uniform(-30.0, 30.0)))
        shims.append(BoxObject(
            name=f"{SHIM_PREFIX}{k}", category="shim", size=(sx, sy, h), mass=cfg.density_kg_m3 * sx * sy * h,
            friction=cfg.friction, color="darkgray", pose=(float(at[0]), float(at[1]), math.degrees(yaw)),
        ))
    return shims


def uneven_scene(scene: Scene, object_name: str, pose: Pose2D, rng: np.random.Generator,
                 config: ShimConfig | None = None) -> Scene:
    """``scene`` with only ``object_name``, at ``pose``, lying on freshly drawn shims (module docstring)."""
    obj = scene.object(object_name)
    if any(o.name.startswith(SHIM_PREFIX) for o in scene.objects):
        raise ConfigError(f"scene {scene.name!r} already has objects named {SHIM_PREFIX}*; rename them")
    moved = obj.with_pose(pose.x, pose.y, math.degrees(pose.yaw))
    shims = draw_shims(moved.footprint(), pose.yaw, rng, config)
    return scene.model_copy(update={"objects": [moved, *shims], "name": f"{scene.name}_uneven"})

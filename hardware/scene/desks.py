"""Seeded random desks: cluttered tables of 5-9 objects of several categories, to test on desks nobody
tuned for (``dexmove bench tasks --random N``).

Each object is drawn from one **category** - a :class:`~hardware.scene.procedural.ProceduralConfig` preset
of the procedural generator - and named the way a person would ("the red book", "the blue can"):

==========  =================================================================================
category    what
==========  =================================================================================
flat        boxes 6-20 cm on a side and 1.2-2.5 cm high (notebooks, phones in a case, coasters)
tall        cylinders 2.5-4 cm in radius and 10-15 cm high (cans, bottles) - they can tip over
long        boxes 18-32 cm long, 5-12 cm wide, 2-5 cm high (keyboards, rulers, pencil cases)
light       small boxes and cylinders of 20-120 g
heavy       boxes and cylinders of 0.4-0.9 kg
compound    LEGO-like stacks of 2-4 bricks
mesh        convex polyhedra and prisms (written as OBJ files into ``mesh_dir``)
==========  =================================================================================

At least a quarter of every desk is tall or flat. Objects are placed apart by rejection sampling, and
two or three named regions are marked on the table for commands such as "move the red box to region 2".
The same seed gives the same desk.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal, get_args

import numpy as np
import yaml

from ..errors import SceneError
from ..geometry import Pose2D
from .polygon import circle_polygon, polygon_distance
from .procedural import ProceduralConfig, random_object
from .schema import Region, Scene, SceneObject, Table

__all__ = ["CATEGORIES", "HOME_KEEP_OUT", "Category", "DeskConfig", "random_desk", "write_scene"]

Category = Literal["flat", "tall", "long", "light", "heavy", "compound", "mesh"]
CATEGORIES: tuple[str, ...] = get_args(Category)
TALL_OR_FLAT: tuple[str, ...] = ("tall", "flat")

_BASE = ProceduralConfig()
PRESETS: dict[str, tuple[ProceduralConfig, tuple[str, ...], str]] = {
    "flat": (_BASE.model_copy(update={"box_side_range_m": (0.06, 0.20), "box_height_range_m": (0.012, 0.025),
                                      "mass_range_kg": (0.05, 0.4)}), ("box",), "book"),
    "tall": (_BASE.model_copy(update={"cylinder_radius_range_m": (0.025, 0.04),
                                      "cylinder_height_range_m": (0.10, 0.15), "mass_range_kg": (0.1, 0.4)}),
             ("cylinder",), "can"),
    "long": (_BASE.model_copy(update={"box_side_range_m": (0.05, 0.12), "box_height_range_m": (0.02, 0.05),
                                      "mass_range_kg": (0.1, 0.6)}), ("box",), "case"),
    "light": (_BASE.model_copy(update={"box_side_range_m": (0.04, 0.09), "box_height_range_m": (0.02, 0.06),
                                       "cylinder_radius_range_m": (0.02, 0.035), "cylinder_height_range_m": (0.04, 0.08),
                                       "mass_range_kg": (0.02, 0.12), "density_range_kg_m3": (50.0, 300.0)}),
              ("box", "cylinder"), "block"),
    "heavy": (_BASE.model_copy(update={"box_side_range_m": (0.06, 0.14), "box_height_range_m": (0.03, 0.07),
                                       "cylinder_radius_range_m": (0.03, 0.05), "cylinder_height_range_m": (0.05, 0.09),
                                       "mass_range_kg": (0.4, 0.9), "density_range_kg_m3": (2000.0, 8000.0)}),
              ("box", "cylinder"), "weight"),
    "compound": (_BASE, ("compound",), "bricks"),
    "mesh": (_BASE, ("mesh",), "rock"),
}
"""Per category: the procedural ranges, the families drawn from, and the noun its objects are called."""
LONG_LENGTH_RANGE_M = (0.18, 0.32)
"""A ``long`` box's length (its width comes from the preset's side range)."""
HOME_KEEP_OUT = ((-0.35, 0.0), 0.16)
"""Centre (x, y) and radius (m) of the table under the simulated hand's home pose (``hardware.sim.config``:
wrist at (-0.35, 0, 0.30) m, fingertips up to 24 cm below): no object or target is drawn there."""
COLORS = ("red", "green", "blue", "yellow", "orange", "purple", "white", "black", "brown", "pink")


class DeskConfig:
    """How many objects, of which categories, on which table (metres)."""

    def __init__(self, objects: tuple[int, int] = (5, 9), categories: tuple[str, ...] = CATEGORIES,
                 table_size_m: tuple[float, float] = (1.0, 0.8), min_gap_m: float = 0.03,
                 edge_margin_m: float = 0.04, regions: tuple[int, int] = (2, 3), region_size_m: float = 0.16,
                 keep_out: tuple[tuple[float, float], float] | None = HOME_KEEP_OUT):
        unknown = sorted(set(categories) - set(CATEGORIES))
        if unknown:
            raise SceneError("<random_desk>", [f"unknown categories {unknown}; known: {list(CATEGORIES)}"])
        if not 1 <= objects[0] <= objects[1] <= 20:
            raise SceneError("<random_desk>", [f"objects must be (low, high) with 1 <= low <= high <= 20, got {objects}"])
        self.objects, self.categories, self.table_size_m = objects, tuple(categories), table_size_m
        self.min_gap_m, self.edge_margin_m, self.regions, self.region_size_m = (min_gap_m, edge_margin_m, regions,
                                                                                region_size_m)
        self.keep_out = keep_out
        """A disc ((x, y), radius m) kept free of objects and regions (default: under the hand's home pose)."""


def random_desk(seed: int, config: DeskConfig | None = None, mesh_dir: Path | None = None) -> Scene:
    """The desk of ``seed``: ``config.objects`` objects apart on the table, named by colour and category,
    and a few regions on the free table. ``mesh`` objects need ``mesh_dir`` (else they are left out)."""
    cfg = config or DeskConfig()
    rng = np.random.default_rng([seed, 23])
    n = int(rng.integers(cfg.objects[0], cfg.objects[1] + 1))
    allowed = [c for c in cfg.categories if c != "mesh" or mesh_dir is not None]
    kinds = _categories(rng, n, allowed)
    hx, hy = cfg.table_size_m[0] / 2 - cfg.edge_margin_m, cfg.table_size_m[1] / 2 - cfg.edge_margin_m
    objects: list[SceneObject] = []
    names: set[str] = set()
    for kind in kinds:
        obj = _draw(rng, kind, names, mesh_dir)
        placed = _place(rng, obj, objects, hx, hy, cfg.min_gap_m, _keep_out_disc(cfg))
        if placed is not None:
            objects.append(placed)
            names.add(placed.name)
    if len(objects) < cfg.objects[0]:
        raise SceneError(f"<random_desk seed={seed}>", [f"placed only {len(objects)} of {n} objects on the "
                                                        f"{cfg.table_size_m} m table; ask for fewer"])
    regions = _regions(rng, objects, cfg, hx, hy)
    return Scene(name=f"desk_{seed}", description=f"random desk {seed}: {len(objects)} objects ({', '.join(kinds)})",
                 table=Table(size=cfg.table_size_m), objects=objects, regions=regions)


def _categories(rng: np.random.Generator, n: int, allowed: list[str]) -> list[str]:
    """``n`` categories, at least a quarter of them tall or flat (when those are allowed)."""
    kinds = [allowed[int(rng.integers(len(allowed)))] for _ in range(n)]
    tall_flat = [c for c in TALL_OR_FLAT if c in allowed]
    need = math.ceil(n / 4) if tall_flat else 0
    have = [i for i, k in enumerate(kinds) if k in TALL_OR_FLAT]
    others = [i for i in range(n) if i not in have]
    for i in others[: max(0, need - len(have))]:
        kinds[i] = tall_flat[int(rng.integers(len(tall_flat)))]
    return kinds


def _draw(rng: np.random.Generator, kind: str, taken: set[str], mesh_dir: Path | None) -> SceneObject:
    preset, families, noun = PRESETS[kind]
    family = families[int(rng.integers(len(families)))]
    obj = random_object(rng, "object", preset, mesh_dir, family)  # type: ignore[arg-type]
    if kind == "long":
        length = float(rng.uniform(*LONG_LENGTH_RANGE_M))
        obj = obj.model_copy(update={"size": (round(length, 4), *obj.size[1:])})
    colors = [c for c in COLORS if f"{c} {noun}" not in taken] or list(COLORS)
    color = colors[int(rng.integers(len(colors)))]
    name = f"{color} {noun}"
    k = 2
    while name in taken:
        name, k = f"{color} {noun} {k}", k + 1
    return obj.model_copy(update={"name": name, "color": color, "category": noun, "aliases": []})


def _keep_out_disc(cfg: DeskConfig) -> list[np.ndarray]:
    return [] if cfg.keep_out is None else [circle_polygon(cfg.keep_out[0], cfg.keep_out[1])]


def _place(rng: np.random.Generator, obj: SceneObject, placed: list[SceneObject], hx: float, hy: float,
           gap_m: float, keep_out: list[np.ndarray], tries: int = 400) -> SceneObject | None:
    local = obj.local_footprint()
    others = [o.footprint() for o in placed]
    for _ in range(tries):
        pose = Pose2D(float(rng.uniform(-hx, hx)), float(rng.uniform(-hy, hy)), float(rng.uniform(-math.pi, math.pi)))
        fp = pose.transform_points(local)
        if np.any(np.abs(fp) > [hx, hy]):
            continue
        if any(polygon_distance(fp, k) <= 0.0 for k in keep_out):
            continue
        if all(polygon_distance(fp, other) >= gap_m for other in others):
            return obj.with_pose(round(pose.x, 4), round(pose.y, 4), round(math.degrees(pose.yaw), 2))
    return None


def _regions(rng: np.random.Generator, objects: list[SceneObject], cfg: DeskConfig, hx: float,
             hy: float) -> list[Region]:
    """Regions on free parts of the table (square, ``region_size_m``), numbered ``region 1``, ``region 2``..."""
    want = int(rng.integers(cfg.regions[0], cfg.regions[1] + 1))
    half = cfg.region_size_m / 2
    out: list[Region] = []
    footprints = [o.footprint() for o in objects] + _keep_out_disc(cfg)
    for _ in range(300):
        if len(out) == want:
            break
        c = (float(rng.uniform(-hx + half, hx - half)), float(rng.uniform(-hy + half, hy - half)))
        square = np.array([[c[0] - half, c[1] - half], [c[0] + half, c[1] - half], [c[0] + half, c[1] + half],
                           [c[0] - half, c[1] + half]])
        if any(polygon_distance(square, f) < 0.01 for f in footprints):
            continue
        if any(math.hypot(c[0] - r.center[0], c[1] - r.center[1]) < 2 * half + 0.02 for r in out):
            continue
        out.append(Region(name=f"region {len(out) + 1}", center=(round(c[0], 4), round(c[1], 4)),
                          size=(cfg.region_size_m, cfg.region_size_m)))
    return out


def write_scene(scene: Scene, path: str | Path) -> Path:
    """Write ``scene`` as a scene file that :func:`~hardware.scene.load_scene` reads back (mesh paths
    absolute). Returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    doc = scene.model_dump(mode="json", exclude_none=True)
    for obj, data in zip(scene.objects, doc["objects"], strict=True):
        if data.get("shape") == "mesh":
            data["mesh"] = str(obj.resolved_mesh_path)
    path.write_text(f"# {scene.description}\n" + yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    return path

"""Seeded random objects and scenes: a stand-in for the paper's 88 YCB objects x 4 layouts.

Families: ``box``, ``cylinder``, ``compound`` (a LEGO-like stack of 2-4 bricks) and, only when a
``mesh_dir`` is given to write OBJ files into, ``mesh`` (a random convex polyhedron or an extruded
convex polygon). Masses follow a random density times the object's volume. The same seed, config and
table give the same scene.
"""

from __future__ import annotations

import hashlib
import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Literal, Self

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from ..errors import SceneError
from ..geometry import Pose2D
from .meshes import write_obj
from .polygon import convex_hull_2d, polygon_distance
from .schema import (
    BoxObject,
    CompoundObject,
    CylinderObject,
    MeshObject,
    Scene,
    SceneObject,
    Table,
)

__all__ = ["Family", "ProceduralConfig", "random_object", "random_scene"]

Family = Literal["box", "cylinder", "compound", "mesh"]
Range = tuple[float, float]

#: Draws per object until its centre of mass lies over its support polygon.
MAX_STABILITY_TRIES = 50

CATEGORY: dict[Family, str] = {"box": "box", "cylinder": "can", "compound": "lego", "mesh": "rock"}


class ProceduralConfig(BaseModel):
    """What :func:`random_object` may produce. Every ``*_range`` is ``(low, high)``, drawn uniformly."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    families: tuple[Family, ...] = Field(
        ("box", "cylinder", "compound", "mesh"), min_length=1,
        description="families to draw from; 'mesh' is skipped unless a mesh_dir is given",
    )
    box_side_range_m: Range = Field((0.04, 0.20), description="box length and width (x, y), m")
    box_height_range_m: Range = Field((0.02, 0.12), description="box height (z), m")
    cylinder_radius_range_m: Range = Field((0.02, 0.06), description="cylinder radius, m")
    cylinder_height_range_m: Range = Field((0.04, 0.15), description="cylinder height, m")
    brick_count_range: tuple[int, int] = Field((2, 4), description="bricks per compound, inclusive")
    brick_stud_pitch_m: float = Field(0.016, gt=0, description="brick grid pitch, m (2x4 brick: 0.032 x 0.064)")
    brick_height_m: float = Field(0.0192, gt=0, description="height of one brick, m")
    mesh_side_range_m: Range = Field((0.04, 0.14), description="mesh extent along x and y, m")
    mesh_height_range_m: Range = Field((0.02, 0.10), description="mesh extent along z, m")
    mesh_vertex_range: tuple[int, int] = Field((6, 14), description="random points per mesh hull, inclusive")
    density_range_kg_m3: Range = Field((150.0, 1200.0), description="density, kg/m^3; mass = density x volume")
    mass_range_kg: Range = Field((0.02, 1.0), description="the mass is clipped into this range, kg")
    friction_range: Range = Field((0.2, 1.0), description="object friction coefficient")
    com_offset_fraction: float = Field(
        0.2, ge=0.0, le=0.5,
        description="CoM offset along x and y, drawn within +-fraction x half the bounding box (z: 0)",
    )
    colors: tuple[str, ...] = Field(
        ("red", "green", "blue", "yellow", "orange", "purple", "white", "black", "brown", "cyan"),
        min_length=1, description="colour names to draw from",
    )

    @model_validator(mode="after")
    def _check_ranges(self) -> Self:
        for name, value in self:
            if name.endswith("_range") or "_range_" in name:
                low, high = value
                if not 0 < low <= high:
                    raise ValueError(f"{name} must satisfy 0 < low <= high, got {list(value)}")
        return self


def _uniform(rng: np.random.Generator, bounds: Range) -> float:
    return float(rng.uniform(bounds[0], bounds[1]))


def _common(rng: np.random.Generator, name: str, family: Family, cfg: ProceduralConfig, volume_m3: float,
            half_extent: np.ndarray) -> dict:
    mass = float(np.clip(_uniform(rng, cfg.density_range_kg_m3) * volume_m3, *cfg.mass_range_kg))
    offset = rng.uniform(-1.0, 1.0, size=2) * cfg.com_offset_fraction * half_extent[:2]
    return {
        "name": name,
        "category": CATEGORY[family],
        "mass": round(mass, 4),
        "friction": round(_uniform(rng, cfg.friction_range), 3),
        "color": str(cfg.colors[int(rng.integers(len(cfg.colors)))]),
        "com_offset": (round(float(offset[0]), 5), round(float(offset[1]), 5), 0.0),
        "pose": (0.0, 0.0, 0.0),
    }


def _random_box(rng: np.random.Generator, name: str, cfg: ProceduralConfig) -> BoxObject:
    size = np.array([_uniform(rng, cfg.box_side_range_m), _uniform(rng, cfg.box_side_range_m),
                     _uniform(rng, cfg.box_height_range_m)]).round(4)
    common = _common(rng, name, "box", cfg, float(np.prod(size)), size / 2.0)
    return BoxObject(size=tuple(size), **common)


def _random_cylinder(rng: np.random.Generator, name: str, cfg: ProceduralConfig) -> CylinderObject:
    r = round(_uniform(rng, cfg.cylinder_radius_range_m), 4)
    h = round(_uniform(rng, cfg.cylinder_height_range_m), 4)
    common = _common(rng, name, "cylinder", cfg, math.pi * r * r * h, np.array([r, r, h / 2.0]))
    return CylinderObject(size=(r, h), **common)


def _random_compound(rng: np.random.Generator, name: str, cfg: ProceduralConfig) -> CompoundObject:
    """Bricks of 2 x (2..4) studs, each on top of the previous, shifted by whole studs, turned 0 or 90 deg."""
    pitch, h = cfg.brick_stud_pitch_m, cfg.brick_height_m
    n = int(rng.integers(cfg.brick_count_range[0], cfg.brick_count_range[1] + 1))
    parts, centre = [], np.zeros(2)
    for i in range(n):
        studs = int(rng.integers(2, 5))
        yaw = float(rng.choice([0.0, 90.0]))
        if i:  # stay on the brick below: shift by at most one stud
            centre = centre + rng.integers(-1, 2, size=2) * pitch
        parts.append({"size": (studs * pitch, 2 * pitch, h), "pos": (*centre, i * h), "yaw": yaw})
    draft = CompoundObject(name=name, mass=1.0, pose=(0.0, 0.0, 0.0), parts=parts)
    lo, hi = draft.local_bounds()
    mid = (lo + hi) / 2.0  # put the frame at the bounding-box centre
    for part in parts:
        part["pos"] = tuple(round(float(v), 5) for v in np.asarray(part["pos"]) - mid)
    volume = sum(float(np.prod(p["size"])) for p in parts)
    common = _common(rng, name, "compound", cfg, volume, (hi - lo) / 2.0)
    return CompoundObject(parts=parts, **common)


def _spread_angles(rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` angles (rad) around the circle with no gap wider than 2 x 360/n degrees."""
    return (np.arange(n) + rng.uniform(0.1, 0.9, size=n)) * (2.0 * np.pi / n)


def _random_mesh(rng: np.random.Generator, name: str, cfg: ProceduralConfig, mesh_dir: Path) -> MeshObject:
    """A convex polyhedron (a flat base polygon under random points) or a prism over a convex polygon.

    Both stand on a flat face around their centre, so they rest without tipping.
    """
    import trimesh  # imported here: importing hardware.scene stays fast

    extent = np.array([_uniform(rng, cfg.mesh_side_range_m), _uniform(rng, cfg.mesh_side_range_m),
                       _uniform(rng, cfg.mesh_height_range_m)])
    n = int(rng.integers(max(cfg.mesh_vertex_range[0], 4), max(cfg.mesh_vertex_range[1], 4) + 1))
    angles = _spread_angles(rng, n)
    ring = np.stack([np.cos(angles), np.sin(angles)], axis=1) * rng.uniform(0.35, 0.5, size=(n, 1))
    base = np.c_[ring, np.full(n, -0.5)]
    if rng.random() < 0.5:  # polyhedron: random points above the base, one of them at the top
        top = rng.uniform([-0.5, -0.5, -0.3], [0.5, 0.5, 0.5], size=(n, 3))
        top[0, 2] = 0.5
    else:  # prism
        top = np.c_[ring, np.full(n, 0.5)]
    hull = trimesh.Trimesh(np.concatenate([base, top])).convex_hull
    lo, hi = hull.bounds
    vertices = np.round((hull.vertices - (lo + hi) / 2.0) / (hi - lo) * extent, 6)  # exact extents, centred
    mesh = trimesh.Trimesh(vertices).convex_hull  # hull of the rounded points: what the OBJ holds
    slug = re.sub(r"[^a-z0-9]+", "_", name.lower()).strip("_") or "object"
    digest = hashlib.sha1(mesh.vertices.tobytes() + mesh.faces.tobytes()).hexdigest()[:10]
    path = Path(mesh_dir).resolve() / f"{slug}_{digest}.obj"
    if not path.is_file():
        write_obj(mesh.vertices, mesh.faces, path)
    common = _common(rng, name, "mesh", cfg, float(mesh.volume), extent / 2.0)
    return MeshObject.model_validate({**common, "shape": "mesh", "mesh": str(path)})


def _support(obj: SceneObject) -> tuple[np.ndarray, list[np.ndarray]]:
    """Support polygon (K, 2) of ``obj`` on the table and the centres of mass (2,) that must lie over it.

    Both in the object frame: the centre of mass as given (``center_of_mass()``) and, for meshes and
    compounds, the volume centroid a simulator computes when no offset is applied.
    """
    lo, _ = obj.local_bounds()
    points = [obj.center_of_mass()[:2]]
    if isinstance(obj, CompoundObject):
        low = [p for p in obj.parts if abs(p.pos[2] - p.size[2] / 2.0 - lo[2]) < 1e-9]
        support = convex_hull_2d(np.concatenate([p.corners()[:, :2] for p in low]))
        volumes = np.array([np.prod(p.size) for p in obj.parts])
        points.append((np.array([p.pos for p in obj.parts]) * volumes[:, None]).sum(0)[:2] / volumes.sum())
    elif isinstance(obj, MeshObject):
        import trimesh  # lazy: trimesh loads only for meshes

        vertices, faces = obj.mesh_arrays()
        support = convex_hull_2d(vertices[vertices[:, 2] < lo[2] + 1e-6][:, :2])
        points.append(np.asarray(trimesh.Trimesh(vertices, faces).center_mass)[:2])
    else:
        support = obj.local_footprint()
    return support, points


def _is_stable(obj: SceneObject, margin_fraction: float = 0.1) -> bool:
    """Whether every centre of mass of ``obj`` lies over its support polygon, by a margin."""
    support, points = _support(obj)
    if len(support) < 3:
        return False
    margin = margin_fraction * float(np.min(np.ptp(support, axis=0))) / 2.0
    edges = np.roll(support, -1, axis=0) - support
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1) / np.linalg.norm(edges, axis=1, keepdims=True)
    return all(float(((p - support) * normals).sum(1).max()) <= -margin for p in points)  # outward normals


def _allowed(cfg: ProceduralConfig, mesh_dir: Path | None) -> list[Family]:
    families = [f for f in cfg.families if f != "mesh" or mesh_dir is not None]
    if not families:
        raise SceneError("<procedural>", ["ProceduralConfig.families allows only 'mesh', which needs a mesh_dir "
                                          "to write the OBJ files into; pass mesh_dir or allow other families"])
    return list(dict.fromkeys(families))


def random_object(
    rng: np.random.Generator,
    name: str,
    config: ProceduralConfig | None = None,
    mesh_dir: Path | None = None,
    family: Family | None = None,
) -> SceneObject:
    """One random object named ``name`` at pose (0, 0, 0); ``family`` picks one, else drawn at random.

    Objects whose centre of mass would not lie over their base (overhanging brick stacks) are redrawn.
    """
    cfg = config or ProceduralConfig()
    families = _allowed(cfg, mesh_dir)
    if family is None:
        family = families[int(rng.integers(len(families)))]
    elif family == "mesh" and mesh_dir is None:
        raise SceneError("<procedural>", ["family 'mesh' needs a mesh_dir to write the OBJ file into"])
    make = {"box": _random_box, "cylinder": _random_cylinder, "compound": _random_compound}.get(family)
    for _ in range(MAX_STABILITY_TRIES):
        obj = make(rng, name, cfg) if make else _random_mesh(rng, name, cfg, mesh_dir)  # type: ignore[arg-type]
        if _is_stable(obj):
            return obj
    raise SceneError("<procedural>", [f"no stable {family} object in {MAX_STABILITY_TRIES} draws; widen the "
                                      "ProceduralConfig ranges or lower com_offset_fraction"])


def random_scene(
    seed: int,
    n_objects: int,
    table_size: tuple[float, float] = (1.0, 0.8),
    config: ProceduralConfig | None = None,
    mesh_dir: Path | None = None,
    *,
    min_gap_m: float = 0.01,
    edge_margin_m: float = 0.01,
    keep_out: Sequence[np.ndarray] = (),
    max_tries: int = 400,
) -> Scene:
    """A scene ``procedural_<seed>`` with ``n_objects`` random objects placed apart on the table.

    The first objects cover every allowed family once (in a random order); the rest are drawn at
    random. Poses come from rejection sampling: inside the table by ``edge_margin_m`` and at least
    ``min_gap_m`` from every object placed before and from each ``keep_out`` polygon ((K, 2) convex,
    CCW, table frame, m; e.g. the area under the hand's home pose); SceneError if an object finds no
    place in ``max_tries`` draws.
    """
    if n_objects < 1:
        raise SceneError(f"<random_scene seed={seed}>", [f"n_objects must be >= 1, got {n_objects}"])
    cfg = config or ProceduralConfig()
    rng = np.random.default_rng(seed)
    families = _allowed(cfg, mesh_dir)
    order = [families[i] for i in rng.permutation(len(families))]
    hx, hy = table_size[0] / 2.0 - edge_margin_m, table_size[1] / 2.0 - edge_margin_m
    placed: list[SceneObject] = []
    blocked = [convex_hull_2d(np.asarray(k, dtype=float)) for k in keep_out]
    footprints: list[np.ndarray] = []
    for i in range(n_objects):
        family = order[i] if i < len(order) else families[int(rng.integers(len(families)))]
        obj = random_object(rng, f"{CATEGORY[family]} {i + 1}", cfg, mesh_dir, family)
        local = obj.local_footprint()
        for _ in range(max_tries):
            pose = Pose2D(float(rng.uniform(-hx, hx)), float(rng.uniform(-hy, hy)), float(rng.uniform(-np.pi, np.pi)))
            fp = pose.transform_points(local)
            if np.any(np.abs(fp) > [hx, hy]):
                continue
            if all(polygon_distance(fp, other) >= min_gap_m for other in footprints + blocked):
                break
        else:
            raise SceneError(
                f"<random_scene seed={seed}>",
                [f"could not place object {i + 1} of {n_objects} ({obj.name!r}, footprint "
                 f"{np.ptp(local, axis=0).round(3).tolist()} m) on the {table_size[0]} x {table_size[1]} m table "
                 f"after {max_tries} tries with {min_gap_m} m gaps; ask for fewer or smaller objects or a "
                 "larger table"],
            )
        placed.append(obj.with_pose(round(pose.x, 5), round(pose.y, 5), round(math.degrees(pose.yaw), 3)))
        footprints.append(placed[-1].footprint())
    return Scene(
        name=f"procedural_{seed}",
        description=f"{n_objects} random objects (seed {seed})",
        table=Table(size=table_size),
        objects=placed,
    )

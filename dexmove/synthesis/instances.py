"""Object instances (Sec. 3.1.1): a scene object or a procedural one, randomly scaled and rotated,
alone on a plain table at the table centre.

The table is uniform, so physics is invariant to planar translation: contacts and feasible directions
are found with the object at the origin, and each episode is later shifted on the table so that its
start and target both fit (:mod:`dexmove.synthesis.trajectory`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from hardware.scene import ProceduralConfig, Scene, Table, load_scene, random_object, resolve_scene
from hardware.scene.schema import BoxObject, BoxPart, CompoundObject, CylinderObject, MeshObject, ObjectBase

from .config import ObjectSourceConfig
from .geometry import ObjectGeometry

TABLE_SIZE_M = (1.0, 0.8)
"""The synthesis table: the default scene's table (m)."""
INSTANCE_NAME = "object"
"""Name of the one object in an instance's scene."""
PROCEDURAL_FAMILIES = ("box", "cylinder", "compound")
"""Procedural families used (meshes need a folder to write OBJ files into, which remote workers lack)."""


@dataclass
class ObjectInstance:
    """One object, scaled and rotated, at ``(0, 0, yaw)`` on its own table."""

    obj: ObjectBase
    source: str
    """``scene:<name>`` or ``procedural``."""
    scale: tuple[float, float, float]
    yaw_rad: float
    geometry: ObjectGeometry

    @property
    def scene(self) -> Scene:
        return Scene(name="synthesis", table=Table(size=TABLE_SIZE_M), objects=[self.obj])

    @property
    def rest_z_m(self) -> float:
        """Height of the object frame above the table at rest (m)."""
        return self.obj.rest_height()

    def meta(self) -> dict[str, Any]:
        """JSON-able description stored with every episode."""
        return {"name": self.obj.name, "source": self.source, "shape": self.obj.shape,
                "category": self.obj.category, "scale": [round(s, 4) for s in self.scale],
                "mass_kg": self.obj.mass, "friction": self.obj.friction,
                "object": self.obj.model_dump(mode="json", exclude={"aliases", "color"})}


@functools.lru_cache(maxsize=8)
def _scene_objects(scene: str) -> tuple[ObjectBase, ...]:
    return tuple(load_scene(resolve_scene(scene)).objects)


def _scaled(obj: ObjectBase, s: np.ndarray) -> ObjectBase:
    """A copy of ``obj`` scaled per axis by ``s`` (3,), mass by the volume ratio."""
    mass = round(float(obj.mass * np.prod(s)), 5)
    common = {"mass": mass, "pose": (0.0, 0.0, 0.0), "com_offset": tuple(np.asarray(obj.com_offset) * s)}
    if isinstance(obj, BoxObject):
        return obj.model_copy(update={**common, "size": tuple(np.asarray(obj.size) * s)})
    if isinstance(obj, CylinderObject):
        return obj.model_copy(update={**common, "size": (obj.radius * s[0], obj.height * s[2])})
    if isinstance(obj, CompoundObject):
        parts = [BoxPart(size=tuple(np.asarray(p.size) * s), pos=tuple(np.asarray(p.pos) * s), yaw=p.yaw)
                 for p in obj.parts]
        return obj.model_copy(update={**common, "parts": parts})
    if isinstance(obj, MeshObject):
        return obj.model_copy(update={**common, "scale": tuple(np.asarray(obj.scale_xyz) * s),
                                      "mesh": str(obj.resolved_mesh_path)})
    raise ValueError(f"object {obj.name!r}: cannot scale shape {obj.shape!r}")  # pragma: no cover


def draw_instance(rng: np.random.Generator, cfg: ObjectSourceConfig, seed: int = 0) -> ObjectInstance:
    """An object instance from the unit's generator ``rng``: a scene object (random uniform scale plus
    a small per-axis jitter for boxes and cylinders) or a procedural object, at a random yaw."""
    yaw = float(rng.uniform(-math.pi, math.pi))
    use_procedural = cfg.scene is None or rng.random() < cfg.procedural_fraction
    if use_procedural:
        if cfg.procedural_pool > 0:
            k = int(rng.integers(cfg.procedural_pool))
            obj = random_object(np.random.default_rng([seed, 7919, k]), INSTANCE_NAME,
                                ProceduralConfig(families=PROCEDURAL_FAMILIES))
        else:
            obj = random_object(rng, INSTANCE_NAME, ProceduralConfig(families=PROCEDURAL_FAMILIES))
        s = np.ones(3)
        source = "procedural"
        obj = obj.model_copy(update={"pose": (0.0, 0.0, 0.0)})
    else:
        objects = _scene_objects(cfg.scene)
        base = objects[int(rng.integers(len(objects)))]
        s = np.full(3, rng.uniform(*cfg.scale_range))
        if isinstance(base, BoxObject | CylinderObject):
            s = s * (1.0 + rng.uniform(-cfg.aspect_jitter, cfg.aspect_jitter, 3))
        obj = _scaled(base, s).model_copy(update={"name": base.name, "aliases": []})
        source = f"scene:{cfg.scene}"
    obj = obj.model_copy(update={"pose": (0.0, 0.0, math.degrees(yaw))})
    return ObjectInstance(obj=obj, source=source, scale=tuple(float(v) for v in s), yaw_rad=yaw,
                          geometry=ObjectGeometry.of(obj))

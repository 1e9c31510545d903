"""Scene-file schema: the table, the objects on it, named regions and people (pydantic v2 models).

Frames and units
----------------
* **Table frame**: origin at the centre of the table top, x away from the robot, y to the robot's
  left, z up; yaw counter-clockwise seen from above.
* **Object frame**: box and cylinder: the geometric centre (cylinder axis along z); compound: the
  frame the parts' ``pos`` are given in; mesh: the mesh file's own origin, after ``scale``.
* Files use metres and **degrees** (``pose: [x, y, yaw_deg]``, ``yaw``); the methods return metres and
  radians (``pose2d``, ``yaw_rad``). Masses are kilograms; friction coefficients are unitless.

Every number has a physically sensible range (mass 1 g .. 100 kg, sizes 2 mm .. 2 m, friction 0.01 .. 3,
yaw within ten turns, ...), listed with its reasons in :mod:`hardware.scene.ranges`; the extents of a
compound or a scaled mesh are checked against the object size range too.

Every model forbids unknown keys and is frozen. Load files with :func:`hardware.scene.load_scene`,
which turns validation errors into a :class:`~hardware.errors.SceneError` with YAML line numbers.
"""

from __future__ import annotations

import difflib
import math
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal, Self, get_args

import numpy as np
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    PrivateAttr,
    ValidationInfo,
    field_validator,
    model_validator,
)

from ..errors import RegistryError
from ..geometry import Pose2D
from . import meshes
from .checks import raise_problems, scene_problems, table_problems
from .colors import RGBA, parse_color
from .polygon import circle_polygon, convex_hull_2d, rectangle
from .ranges import (
    MAX_LIST,
    MAX_OBJECTS,
    AreaSide,
    Coordinate,
    FrictionCoefficient,
    Length,
    Mass,
    MeshScale,
    TableSide,
    YawDeg,
    number,
)
from .yamlio import safe_resolve

__all__ = [
    "ShapeName",
    "SHAPES",
    "FrictionCombine",
    "FrictionPatch",
    "Table",
    "BoxPart",
    "Landmark",
    "ObjectBase",
    "BoxObject",
    "CylinderObject",
    "CompoundObject",
    "MeshObject",
    "SceneObject",
    "Region",
    "Person",
    "Scene",
    "combine_friction",
]

Vec2 = tuple[Coordinate, Coordinate]
Vec3 = tuple[Coordinate, Coordinate, Coordinate]
Size2 = tuple[Length, Length]
Size3 = tuple[Length, Length, Length]
Name = Annotated[str, Field(min_length=1)]

ShapeName = Literal["box", "cylinder", "compound", "mesh"]
SHAPES: tuple[str, ...] = get_args(ShapeName)
FrictionCombine = Literal["geometric", "min", "max", "mean"]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def _clean_name(value: str) -> str:
    value = " ".join(value.split())
    if not value:
        raise ValueError("names must not be empty or blank")
    return value


def combine_friction(a: float, b: float, mode: FrictionCombine = "geometric") -> float:
    """Friction coefficient of a contact between surfaces with coefficients ``a`` and ``b``.

    ``geometric``: sqrt(a * b); ``min``/``max``: the smaller/larger; ``mean``: (a + b) / 2.
    """
    if mode == "geometric":
        return math.sqrt(a * b)
    if mode == "min":
        return min(a, b)
    if mode == "max":
        return max(a, b)
    return 0.5 * (a + b)


# ----------------------------------------------------------------------------------------------- table
class FrictionPatch(_Model):
    """A rectangular strip on the table top (tape, a mat) with its own friction, axis-aligned."""

    name: Name
    center: Vec2 = Field(description="centre (x, y) in the table frame, m")
    size: tuple[AreaSide, AreaSide] = Field(description="full extents (x, y), m, 0.002 .. 5")
    friction: FrictionCoefficient = Field(description="Coulomb friction coefficient of the patch surface, 0.01 .. 3")

    _clean = field_validator("name")(_clean_name)

    def rectangle(self) -> np.ndarray:
        """Outline (4, 2) in the table frame, m, CCW."""
        return rectangle(self.center, self.size)

    def contains(self, xy: np.ndarray | tuple[float, float]) -> bool:
        """Whether the table point ``xy`` (m) lies on the patch (edges included)."""
        d = np.abs(np.asarray(xy, dtype=float) - np.asarray(self.center))
        return bool(np.all(d <= np.asarray(self.size) / 2.0 + 1e-12))


class Table(_Model):
    """The table top: a rectangle centred on the table-frame origin, with optional friction patches."""

    size: tuple[TableSide, TableSide] = Field(description="full extents (x, y) of the table top, m, 0.1 .. 5")
    friction: FrictionCoefficient = Field(0.5, description="Coulomb friction coefficient of the bare table, 0.01 .. 3")
    patches: list[FrictionPatch] = Field(default_factory=list, max_length=MAX_LIST,
                                         description="friction strips on the table")
    friction_combine: FrictionCombine = Field(
        "geometric",
        description="how an object's and a surface's friction coefficients mix in a contact "
        "(see combine_friction); the simulator applies it",
    )

    @model_validator(mode="after")
    def _check_patches(self) -> Self:
        problems = table_problems(self)
        if problems:
            raise_problems(problems)
        return self

    @property
    def half_extents(self) -> np.ndarray:
        """(2,) half sizes (m): the table spans ``[-hx, hx] x [-hy, hy]``."""
        return np.asarray(self.size) / 2.0

    def contains(self, xy: np.ndarray | tuple[float, float], margin_m: float = 0.0) -> bool:
        """Whether ``xy`` (m) is on the table, at least ``margin_m`` inside its edges."""
        return bool(np.all(np.abs(np.asarray(xy, dtype=float)) <= self.half_extents - margin_m))

    def friction_at(self, xy: np.ndarray | tuple[float, float]) -> float:
        """Surface friction coefficient at ``xy`` (m): the last patch containing it, else the table's."""
        for patch in reversed(self.patches):
            if patch.contains(xy):
                return patch.friction
        return self.friction


# --------------------------------------------------------------------------------------------- objects
class BoxPart(_Model):
    """One box of a compound object, in the object frame."""

    size: Size3 = Field(description="full extents (x, y, z), m")
    pos: Vec3 = Field((0.0, 0.0, 0.0), description="centre in the object frame, m")
    yaw: YawDeg = Field(0.0, description="rotation about the object's z axis, degrees")

    @property
    def yaw_rad(self) -> float:
        return math.radians(self.yaw)

    def corners(self) -> np.ndarray:
        """The 8 corners (8, 3) in the object frame, m."""
        half = np.asarray(self.size) / 2.0
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        return (signs * half) @ rot.T + np.asarray(self.pos)


class Landmark(_Model):
    """A named point on an object (a drill's grip, a mug's handle), in the object frame, seen from above.

    Tasks use it, e.g. a handover brings the ``grip`` to the person."""

    name: Name = Field(description="what language calls this part, e.g. 'grip'")
    pos: Vec2 = Field(description="(x, y) in the object frame, m")
    aliases: list[Name] = Field(default_factory=list, max_length=MAX_LIST, description="other names, e.g. 'handle'")

    _clean = field_validator("name")(_clean_name)

    def all_names(self) -> list[str]:
        return [self.name, *self.aliases]


class _Memo:
    """Derived geometry an object computes once; never part of its equality (all memos compare equal)."""

    footprint: np.ndarray | None = None

    def __eq__(self, other: object) -> bool:
        return isinstance(other, _Memo)

    __hash__ = None  # type: ignore[assignment]


class ObjectBase(_Model):
    """Fields and geometry shared by every object shape (use for type hints and isinstance checks).

    See the module docstring for the object frames.
    """

    _memo: _Memo = PrivateAttr(default_factory=lambda: _Memo())

    name: Name = Field(description="unique name; what language refers to")
    mass: Mass = Field(description="mass in kg, 0.001 .. 100")
    friction: FrictionCoefficient | None = Field(None, description="Coulomb friction coefficient, 0.01 .. 3; None: "
                                                 "simulator default")
    color: str | None = Field(None, description="CSS colour name or '#rrggbb'")
    aliases: list[Name] = Field(default_factory=list, max_length=MAX_LIST, description="other names language may use")
    pose: tuple[Coordinate, Coordinate, YawDeg] = Field(description="[x (m), y (m), yaw (deg)] in the table frame")
    com_offset: Vec3 = Field(
        (0.0, 0.0, 0.0), description="centre of mass minus geometric (bounding-box) centre, object frame, m"
    )
    category: str | None = Field(None, description="free text kind, e.g. 'book', 'can'")
    landmarks: list[Landmark] = Field(
        default_factory=list, max_length=MAX_LIST, description="named points on the object (grip, handle), object frame, m"
    )

    DEFAULT_RGBA: ClassVar[RGBA] = (0.6, 0.6, 0.6, 1.0)

    _clean = field_validator("name")(_clean_name)

    @field_validator("aliases")
    @classmethod
    def _clean_aliases(cls, value: list[str]) -> list[str]:
        return [_clean_name(a) for a in value]

    @field_validator("landmarks")
    @classmethod
    def _unique_landmarks(cls, value: list[Landmark]) -> list[Landmark]:
        seen: set[str] = set()
        for lm in value:
            for n in lm.all_names():
                if n.lower() in seen:
                    raise ValueError(f"landmark name {n!r} is given twice; landmark names and aliases must be unique")
                seen.add(n.lower())
        return value

    def landmark(self, name: str) -> Landmark:
        """The landmark with this name or alias (case-insensitive); RegistryError lists the known ones."""
        return _lookup("landmark", self.name, self.landmarks, name, lambda m: m.all_names())

    @field_validator("color")
    @classmethod
    def _check_color(cls, value: str | None) -> str | None:
        if value is not None:
            parse_color(value)  # raises ValueError listing the known names
        return value

    # -- geometry in the object frame (subclasses implement these two)
    def local_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower (3,) and upper (3,) corners of the axis-aligned bounding box, object frame, m."""
        raise NotImplementedError

    def _outline_points(self) -> np.ndarray:
        """Points (N, 2) in the object frame whose convex hull is the outline seen from above."""
        raise NotImplementedError

    # -- derived
    @property
    def pose2d(self) -> Pose2D:
        """Pose on the table in metres and radians."""
        return Pose2D.from_degrees(*self.pose)

    def model_copy(self, *, update: dict[str, Any] | None = None, deep: bool = False) -> Self:
        out = super().model_copy(update=update, deep=deep)
        out._memo = _Memo() if update else self._memo  # the shape may have changed
        return out

    def local_footprint(self) -> np.ndarray:
        """Convex outline (K, 2) CCW of the object seen from above, object frame, m (computed once, read-only)."""
        if self._memo.footprint is None:
            hull = convex_hull_2d(self._outline_points())
            hull.setflags(write=False)
            self._memo.footprint = hull
        return self._memo.footprint

    def footprint(self, pose: Pose2D | None = None) -> np.ndarray:
        """Convex outline (K, 2) CCW on the table, table frame, m, at ``pose`` (default: ``pose2d``)."""
        return (pose or self.pose2d).transform_points(self.local_footprint())

    def rest_height(self) -> float:
        """Height (m) of the object-frame origin above the table when the object rests on it."""
        return float(-self.local_bounds()[0][2])

    def geometric_center(self) -> np.ndarray:
        """Centre (3,) of the bounding box, object frame, m."""
        lo, hi = self.local_bounds()
        return (lo + hi) / 2.0

    def center_of_mass(self) -> np.ndarray:
        """Centre of mass (3,), object frame, m: ``geometric_center() + com_offset``."""
        return self.geometric_center() + np.asarray(self.com_offset)

    def rgba(self) -> RGBA:
        """Colour as RGBA in [0, 1]; a neutral default per shape when ``color`` is not given."""
        return parse_color(self.color) if self.color else self.DEFAULT_RGBA

    def all_names(self) -> list[str]:
        """``[name, *aliases]``."""
        return [self.name, *self.aliases]

    def with_pose(self, x: float, y: float, yaw_deg: float) -> Self:
        """A copy at another pose (file units: m, m, degrees); resolved paths are kept."""
        return self.model_copy(update={"pose": (float(x), float(y), float(yaw_deg))})


class BoxObject(ObjectBase):
    """A box; ``size`` is its full extents (x, y, z) in metres. Origin at its centre."""

    shape: Literal["box"] = "box"
    size: Size3 = Field(description="full extents (x, y, z), m")

    DEFAULT_RGBA: ClassVar[RGBA] = (0.72, 0.58, 0.42, 1.0)  # cardboard

    def local_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        half = np.asarray(self.size) / 2.0
        return -half, half

    def _outline_points(self) -> np.ndarray:
        return rectangle((0.0, 0.0), self.size[:2])


class CylinderObject(ObjectBase):
    """An upright cylinder; ``size`` is ``[radius, height]`` in metres. Origin at its centre, axis z."""

    shape: Literal["cylinder"] = "cylinder"
    size: Size2 = Field(description="[radius, height], m")

    DEFAULT_RGBA: ClassVar[RGBA] = (0.75, 0.75, 0.78, 1.0)  # tin

    @property
    def radius(self) -> float:
        return self.size[0]

    @property
    def height(self) -> float:
        return self.size[1]

    def local_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        r, h = self.size
        return np.array([-r, -r, -h / 2.0]), np.array([r, r, h / 2.0])

    def _outline_points(self) -> np.ndarray:
        return circle_polygon((0.0, 0.0), self.radius)


class CompoundObject(ObjectBase):
    """A rigid union of boxes (e.g. stacked LEGO bricks) given in the object frame."""

    shape: Literal["compound"] = "compound"
    parts: list[BoxPart] = Field(min_length=1, max_length=MAX_LIST, description="boxes in the object frame")

    DEFAULT_RGBA: ClassVar[RGBA] = (0.85, 0.85, 0.8, 1.0)

    def _corners(self) -> np.ndarray:
        return np.concatenate([p.corners() for p in self.parts])

    def local_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        corners = self._corners()
        return corners.min(0), corners.max(0)

    def _outline_points(self) -> np.ndarray:
        return self._corners()[:, :2]


class MeshObject(ObjectBase):
    """A triangle mesh from a file (OBJ, STL, ... anything trimesh reads), in the file's own frame.

    ``mesh`` is relative to the scene file (the loader passes the scene's folder as the validation
    context ``{"base_dir": Path}``; without one it is relative to the working directory).
    """

    shape: Literal["mesh"] = "mesh"
    mesh: Name = Field(description="mesh file, relative to the scene file")
    scale: MeshScale | tuple[MeshScale, MeshScale, MeshScale] = Field(
        1.0, description="uniform or per-axis (x, y, z) factor applied to the file's coordinates"
    )
    collision: meshes.CollisionMode = Field(
        "hull", description="hull: one convex hull; decompose: convex decomposition with CoACD"
    )
    decompose_threshold: Annotated[float, BeforeValidator(number)] = Field(
        0.05, description="CoACD concavity threshold for collision: decompose (0.01 fine .. 1 coarse)",
        ge=0.01,
        le=1.0,
    )

    DEFAULT_RGBA: ClassVar[RGBA] = (0.65, 0.65, 0.65, 1.0)
    _resolved_mesh_path: Path | None = PrivateAttr(None)

    @field_validator("scale", mode="before")
    @classmethod
    def _check_scale(cls, value: Any) -> Any:
        ok_number = isinstance(value, int | float) and not isinstance(value, bool)
        ok_list = isinstance(value, list | tuple) and len(value) == 3
        if not (ok_number or ok_list):
            raise ValueError(f"scale must be a number or a list of 3 numbers [sx, sy, sz], got {value!r}")
        return value

    @model_validator(mode="after")
    def _resolve_mesh(self, info: ValidationInfo) -> Self:
        base = (info.context or {}).get("base_dir") if isinstance(info.context, dict) else None
        path = Path(self.mesh).expanduser()
        if not path.is_absolute():
            path = Path(base or Path.cwd()) / path
        path = safe_resolve(path)
        problem = meshes.mesh_path_problem(path)
        if problem is not None:
            raise_problems([(("mesh",), f"{problem} (mesh paths are relative to the scene file's folder)")])
        self._resolved_mesh_path = path
        return self

    @property
    def resolved_mesh_path(self) -> Path:
        """Absolute path of the mesh file."""
        assert self._resolved_mesh_path is not None  # set by validation
        return self._resolved_mesh_path

    @property
    def scale_xyz(self) -> tuple[float, float, float]:
        """Per-axis scale factors."""
        s = self.scale
        return (float(s), float(s), float(s)) if isinstance(s, int | float) else (s[0], s[1], s[2])

    def mesh_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """The visual mesh: vertices (N, 3) in the object frame after scale (m), faces (M, 3) int."""
        return meshes.load_mesh_arrays(self.resolved_mesh_path, self.scale_xyz)

    def convex_pieces(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Convex collision pieces ``[(vertices (N, 3) m, faces (M, 3) int), ...]`` in the object frame.

        One piece (the convex hull) for ``collision: hull``, CoACD pieces for ``decompose``.
        Cached per file; raises SceneError if the file is unreadable or coacd is not installed.
        """
        return meshes.convex_pieces(self.resolved_mesh_path, self.scale_xyz, self.collision,
                                    self.decompose_threshold)

    def local_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        vertices, _ = self.mesh_arrays()
        return vertices.min(0), vertices.max(0)

    def _outline_points(self) -> np.ndarray:
        return self.local_footprint()

    def local_footprint(self) -> np.ndarray:
        return meshes.mesh_outline(self.resolved_mesh_path, self.scale_xyz)  # cached per file


SceneObject = Annotated[
    BoxObject | CylinderObject | CompoundObject | MeshObject,
    Field(discriminator="shape"),
]


# ------------------------------------------------------------------------------------- regions, people
class Region(_Model):
    """A named rectangle on the table ("region 1"): a target area for tasks."""

    name: Name
    center: Vec2 = Field(description="centre (x, y), table frame, m")
    size: tuple[AreaSide, AreaSide] = Field(description="full extents (x, y) before rotation, m, 0.002 .. 5")
    yaw: YawDeg = Field(0.0, description="rotation about z, degrees")

    _clean = field_validator("name")(_clean_name)

    @property
    def yaw_rad(self) -> float:
        return math.radians(self.yaw)

    @property
    def pose2d(self) -> Pose2D:
        return Pose2D.from_degrees(self.center[0], self.center[1], self.yaw)

    def rectangle(self) -> np.ndarray:
        """Outline (4, 2) CCW, table frame, m."""
        return rectangle(self.center, self.size, self.yaw_rad)

    def contains(self, xy: np.ndarray | tuple[float, float]) -> bool:
        """Whether the table point ``xy`` (m) lies inside the region (edges included)."""
        local = self.pose2d.inverse().transform_points(np.asarray(xy, dtype=float).reshape(1, 2))[0]
        return bool(np.all(np.abs(local) <= np.asarray(self.size) / 2.0 + 1e-12))


class Person(_Model):
    """A person standing by (or off) the table, e.g. the one to hand objects to."""

    name: Name
    position: Vec2 = Field(description="(x, y), table frame, m; may be off the table")
    yaw: YawDeg | None = Field(None, description="facing direction, degrees; None: facing the table centre")

    _clean = field_validator("name")(_clean_name)

    @property
    def yaw_rad(self) -> float:
        """Facing direction (rad); when not given, towards the table centre."""
        if self.yaw is not None:
            return math.radians(self.yaw)
        return math.atan2(-self.position[1], -self.position[0])

    @property
    def pose2d(self) -> Pose2D:
        return Pose2D(float(self.position[0]), float(self.position[1]), self.yaw_rad)


# ------------------------------------------------------------------------------------------------ scene
def _lookup(kind: str, scene: str, items: list[Any], query: str, names_of: Any) -> Any:
    key = " ".join(query.lower().split())
    for item in items:
        if key in (" ".join(n.lower().split()) for n in names_of(item)):
            return item
    known = [n for item in items for n in names_of(item)]
    close = difflib.get_close_matches(query, known, n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    listing = ", ".join(repr(n) for n in known) or "none"
    raise RegistryError(f"no {kind} named {query!r} in scene {scene!r}{hint}; known: {listing}")


class Scene(_Model):
    """A table with objects, regions and people, as described by one scene file."""

    name: Name
    description: str | None = None
    table: Table
    objects: list[SceneObject] = Field(min_length=1, max_length=MAX_OBJECTS)
    regions: list[Region] = Field(default_factory=list, max_length=MAX_LIST)
    people: list[Person] = Field(default_factory=list, max_length=MAX_LIST)

    _source_path: Path | None = PrivateAttr(None)

    @model_validator(mode="after")
    def _check_scene(self) -> Self:
        problems = scene_problems(self)
        if problems:
            raise_problems(problems)
        return self

    @property
    def source_path(self) -> Path | None:
        """The file this scene was loaded from (None when built in code or from text)."""
        return self._source_path

    @property
    def object_names(self) -> list[str]:
        """Primary names of the objects, in file order."""
        return [o.name for o in self.objects]

    def object(self, name_or_alias: str) -> BoxObject | CylinderObject | CompoundObject | MeshObject:
        """The object with this name or alias (case-insensitive); RegistryError lists the names."""
        return _lookup("object", self.name, self.objects, name_or_alias, lambda o: o.all_names())

    def region(self, name: str) -> Region:
        """The region with this name (case-insensitive); RegistryError lists the names."""
        return _lookup("region", self.name, self.regions, name, lambda r: [r.name])

    def person(self, name: str) -> Person:
        """The person with this name (case-insensitive); RegistryError lists the names."""
        return _lookup("person", self.name, self.people, name, lambda p: [p.name])

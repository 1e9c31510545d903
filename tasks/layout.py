"""Desk layouts (YAML): where each object should end up, validated like scene files.

```yaml
scene: default                 # a built-in scene name, a path relative to this file, or an inline mapping
targets:
  keyboard: [0.05, 0.0, 0]     # x (m), y (m), yaw (deg)
  mouse: {pose: [0.05, 0.25, 0]}
  book: {region: region 1, yaw: 90}   # a free spot inside the region; yaw (deg) optional (default: keep)
```

Objects not listed stay where they are and count as obstacles. :func:`load_layout` checks every
target - known object (name or alias), region exists, outline on the table, no two objects on one spot,
yaw within +-3600 degrees - and raises :class:`LayoutError` (a ConfigError: the CLI exits 2) listing each
problem with its line. The file is read once with the bounds of :mod:`hardware.scene.yamlio` (size, aliases,
nesting); a key given twice (a second ``book:``, a second ``scene:``) is refused, never silently the
winner. An inline scene is validated from the layout's own YAML nodes, so its problems carry the
layout file's lines.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import yaml
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError

from hardware.errors import ConfigError, DexMoveError
from hardware.geometry import Pose2D
from hardware.scene import Scene, builtin_scenes, load_scene
from hardware.scene.diagnostics import locate
from hardware.scene.loader import scene_from_document
from hardware.scene.polygon import overlap_depth
from hardware.scene.ranges import Coordinate, YawDeg
from hardware.scene.yamlio import YamlDocument, parse_yaml_text, path_is, read_text_file, safe_resolve
from skills.move_goal import MoveGoal

from .goals import SceneState
from .placement import PlacementConfig, on_table, region_slot

__all__ = ["Layout", "LayoutError", "RegionTarget", "load_layout", "load_layout_text"]


class LayoutError(ConfigError):
    """A layout file could not be loaded or is invalid; ``problems`` has one line per problem."""

    def __init__(self, path: str, problems: list[str]):
        self.path = path
        self.problems = list(problems)
        super().__init__("\n  - ".join([f"invalid layout file {path}: {len(self.problems)} problem(s)", *self.problems]))

    def __reduce__(self):  # rebuilt from its own arguments when it crosses a process boundary
        return (type(self), (self.path, self.problems))


class _M(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class PoseTarget(_M):
    pose: tuple[Coordinate, Coordinate, YawDeg] = Field(description="[x (m), y (m), yaw (deg), within +-3600]")


class RegionTarget(_M):
    region: str = Field(min_length=1, description="region name in the scene")
    yaw: YawDeg | None = Field(None, description="deg, within +-3600; None keeps the object's yaw")


def _target(v: Any) -> Any:
    if isinstance(v, list | tuple):
        return PoseTarget(pose=tuple(v))  # type: ignore[arg-type]
    if isinstance(v, dict) and "region" in v:
        return RegionTarget.model_validate(v)
    if isinstance(v, dict):
        return PoseTarget.model_validate(v)
    raise ValueError(f"expected [x, y, yaw_deg], {{pose: [x, y, yaw_deg]}} or {{region: NAME, yaw: DEG}}, got {v!r}")


Target = Annotated[PoseTarget | RegionTarget, BeforeValidator(_target)]


class LayoutFile(_M):
    scene: str | dict[str, Any] = Field(description="built-in scene name, path relative to the layout, or mapping")
    targets: dict[str, Target] = Field(min_length=1)
    name: str | None = None
    description: str | None = None


@dataclass(frozen=True)
class Layout:
    """A validated layout: the scene and each listed object's target pose (primary names, m and rad)."""

    scene: Scene
    targets: dict[str, Pose2D]
    source: str = "<string>"
    name: str = "layout"

    def goals(self) -> list[MoveGoal]:
        return [MoveGoal.at(n, p, f"{n} to its place in the layout") for n, p in self.targets.items()]


def _where(source: str, node: yaml.Node | None, loc: tuple) -> str:
    line = locate(node, loc)
    return f"{source}:{line}" if line is not None else source


def _scene(spec: str | dict[str, Any], node: yaml.Node | None, base: Path, source: str) -> Scene:
    if isinstance(spec, dict):  # validated from the layout's own node tree: its lines are the layout file's
        return scene_from_document(YamlDocument(source, node, spec), base)
    builtins = builtin_scenes()
    path = Path(spec).expanduser()
    if not path.is_absolute():
        path = base / path
    if path_is(path, "file"):
        return load_scene(path)
    if spec in builtins:
        return load_scene(builtins[spec])
    if Path(spec).stem in builtins and not Path(spec).parent.parts:
        return load_scene(builtins[Path(spec).stem])
    if path_is(path, "any"):  # a directory, a link loop: load_scene says which
        return load_scene(path)
    raise ConfigError(f"{source}: scene {spec[:200]!r}: no file at {str(path)[:300]} and not a built-in scene "
                      f"({', '.join(builtins)})")


def load_layout_text(text: str, source: str = "<string>", base_dir: Path | None = None,
                     cfg: PlacementConfig | None = None) -> Layout:
    """Parse and validate layout YAML ``text``; ``base_dir`` is where relative scene paths start."""
    cfg = cfg or PlacementConfig(gap_m=0.0)
    base = Path(base_dir) if base_dir is not None else Path.cwd()
    doc = parse_yaml_text(text, source, LayoutError)
    doc.refuse_duplicates(LayoutError)  # a second `book:` or `scene:` must not win silently
    node, data = doc.node, doc.data
    if not isinstance(data, dict):
        raise LayoutError(source, [f"{source}: expected a mapping with keys scene, targets, got "
                                   f"{type(data).__name__ if data is not None else 'an empty file'}"])
    try:
        spec = LayoutFile.model_validate(data)
    except ValidationError as exc:
        problems = []
        for err in exc.errors():
            loc = tuple(p for p in err["loc"] if not (isinstance(p, str) and p[0].isupper()))
            label = ".".join(map(str, loc)) or "<top level>"
            problems.append(f"{_where(source, node, loc)}: {label}: {err['msg'].removeprefix('Value error, ')}")
        raise LayoutError(source, list(dict.fromkeys(problems))) from None
    try:
        scene_node = next((v for k, v in node.value if k.value == "scene"), None) \
            if isinstance(node, yaml.MappingNode) else None
        scene = _scene(spec.scene, scene_node, base, source)
    except DexMoveError as exc:
        raise LayoutError(source, [f"{_where(source, node, ('scene',))}: scene: {exc}"]) from None

    problems: list[str] = []
    resolved: dict[str, Pose2D] = {}
    region_targets: list[tuple[str, RegionTarget, str]] = []
    for key, target in spec.targets.items():
        where = _where(source, node, ("targets", key))
        try:
            obj = scene.object(key)
        except KeyError as exc:
            problems.append(f"{where}: targets.{key}: unknown object: {exc}")
            continue
        if obj.name in resolved or any(n == obj.name for n, _, _ in region_targets):
            problems.append(f"{where}: targets.{key}: {obj.name!r} has a target already (names and aliases "
                            "refer to the same object)")
            continue
        if isinstance(target, RegionTarget):
            region_targets.append((obj.name, target, where))
            continue
        x, y, yaw_deg = target.pose
        pose = Pose2D(x, y, math.radians(yaw_deg))
        if not on_table(scene, obj.footprint(pose)):
            hx, hy = scene.table.half_extents
            problems.append(f"{where}: targets.{key}: target ({x}, {y}) m puts {obj.name!r} off the table "
                            f"(the table spans +-{hx:.2f} x +-{hy:.2f} m)")
            continue
        resolved[obj.name] = pose
    final = {o.name: o.pose2d for o in scene.objects if o.name not in resolved
             and all(n != o.name for n, _, _ in region_targets)}
    final.update(resolved)
    for name, target, where in region_targets:
        try:
            region = scene.region(target.region)
        except KeyError as exc:
            problems.append(f"{where}: region: {exc}")
            continue
        obj = scene.object(name)
        yaw = math.radians(target.yaw) if target.yaw is not None else obj.pose2d.yaw
        others = {n: scene.object(n).footprint(p) for n, p in final.items()}
        spot = region_slot(scene, region, obj.local_footprint(), yaw, others, cfg)
        if spot is None:
            problems.append(f"{where}: targets.{name}: region {region.name!r} has no free place for {name!r}")
            continue
        resolved[name] = final[name] = spot
    names = list(final)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            if a not in resolved and b not in resolved:
                continue
            depth = overlap_depth(scene.object(a).footprint(final[a]), scene.object(b).footprint(final[b]))
            if depth > 1e-3:
                moved = b if b in resolved else a
                still = "" if (a in resolved and b in resolved) else " (which stays where it is)"
                other = a if moved == b else b
                problems.append(f"{_where(source, node, ('targets', moved))}: targets.{moved}: {moved!r} and "
                                f"{other!r}{still} would be on one spot (overlap {depth * 100:.1f} cm)")
    if problems:
        raise LayoutError(source, problems)
    ordered = {n: resolved[n] for n in [scene.object(k).name for k in spec.targets] if n in resolved}
    return Layout(scene, ordered, source, spec.name or Path(source).stem)


def load_layout(path: str | Path, cfg: PlacementConfig | None = None) -> Layout:
    """Load and validate the layout file at ``path`` (relative scene paths start at its folder)."""
    path = Path(path).expanduser()
    text = read_text_file(path, LayoutError, "layout file")
    return load_layout_text(text, str(path), safe_resolve(path).parent, cfg)


def state_for(layout: Layout) -> SceneState:
    """The scene state with the scene file's poses."""
    return SceneState(layout.scene)

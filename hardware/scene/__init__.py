"""Scene files: the table, the objects on it, regions and people, validated from YAML.

>>> from hardware.scene import load_default_scene
>>> scene = load_default_scene()
>>> scene.object("novel").name
'book'
"""

from .colors import known_color_names, parse_color
from .loader import (
    builtin_scenes,
    default_scene_path,
    load_default_scene,
    load_scene,
    load_scene_text,
    resolve_scene,
)
from .procedural import ProceduralConfig, random_object, random_scene
from .schema import (
    SHAPES,
    BoxObject,
    BoxPart,
    CompoundObject,
    CylinderObject,
    FrictionPatch,
    MeshObject,
    ObjectBase,
    Person,
    Region,
    Scene,
    SceneObject,
    Table,
    combine_friction,
)

__all__ = [
    "SHAPES",
    "BoxObject",
    "BoxPart",
    "CompoundObject",
    "CylinderObject",
    "FrictionPatch",
    "MeshObject",
    "ObjectBase",
    "Person",
    "ProceduralConfig",
    "Region",
    "Scene",
    "SceneObject",
    "Table",
    "builtin_scenes",
    "combine_friction",
    "default_scene_path",
    "known_color_names",
    "load_default_scene",
    "load_scene",
    "load_scene_text",
    "parse_color",
    "random_object",
    "random_scene",
    "resolve_scene",
]

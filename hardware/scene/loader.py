"""Load scene files (YAML) into validated :class:`~hardware.scene.schema.Scene` objects.

Every failure (missing file, YAML syntax, schema violations, inconsistent scenes, missing meshes)
raises :class:`~hardware.errors.SceneError`, whose ``problems`` name the file, the YAML line, the
field and what was expected. Built-in scenes live in ``hardware/scene/data/``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import ValidationError

from ..errors import SceneError
from .diagnostics import duplicate_key_problems, problems_from_validation_error
from .schema import Scene
from .yamlio import YamlDocument, parse_yaml_text, path_is, read_text_file, safe_resolve

__all__ = [
    "DATA_DIR",
    "DEFAULT_SCENE",
    "load_scene",
    "load_scene_text",
    "default_scene_path",
    "load_default_scene",
    "builtin_scenes",
    "resolve_scene",
    "scene_from_document",
]

#: Folder of the scene files shipped with the package.
DATA_DIR = Path(__file__).resolve().parent / "data"
#: Built-in scene used when none is named.
DEFAULT_SCENE = "default"


def parse_yaml(text: str, source: str, error: type[Exception]) -> tuple[yaml.Node | None, Any]:
    """``(node, data)`` of YAML ``text``, parsed once within the bounds of :mod:`hardware.scene.yamlio`; a syntax
    error or a broken bound raises ``error(source, [message])`` naming the file and line."""
    doc = parse_yaml_text(text, source, error)  # type: ignore[arg-type]
    return doc.node, doc.data


def scene_from_document(doc: YamlDocument, base_dir: Path | None = None) -> Scene:
    """Validate a parsed scene document (also an inline scene inside a layout file); SceneError with the
    document's own lines otherwise."""
    source, node, data = doc.source, doc.node, doc.data
    if data is None:
        raise SceneError(source, [f"{source}: the file is empty; expected a mapping with keys "
                                  f"{', '.join(Scene.model_fields)}"])
    if not isinstance(data, dict):
        raise SceneError(source, [f"{source}:1: <top level>: expected a mapping with keys "
                                  f"{', '.join(Scene.model_fields)}, got a {type(data).__name__}"])
    problems = duplicate_key_problems(node, data, source)
    context = {"base_dir": Path(base_dir) if base_dir is not None else Path.cwd()}
    try:
        scene = Scene.model_validate(data, context=context)
    except ValidationError as exc:
        problems += problems_from_validation_error(exc, Scene, data, node, source)
        raise SceneError(source, problems) from None
    if problems:
        raise SceneError(source, problems)
    return scene


def load_scene_text(text: str, source: str = "<string>", base_dir: Path | None = None) -> Scene:
    """Parse and validate scene YAML ``text``.

    ``source`` names the text in messages; ``base_dir`` is where relative mesh paths start
    (default: the working directory).
    """
    return scene_from_document(parse_yaml_text(text, source, SceneError), base_dir)


def load_scene(path: str | Path) -> Scene:
    """Load and validate the scene file at ``path``; mesh paths are relative to its folder."""
    path = Path(path).expanduser()
    text = read_text_file(path, SceneError, "scene file")
    resolved = safe_resolve(path)
    scene = load_scene_text(text, source=str(path), base_dir=resolved.parent)
    scene._source_path = resolved
    return scene


def builtin_scenes() -> dict[str, Path]:
    """Scene files shipped in ``hardware/scene/data/``: file stem (``"default"``) -> path."""
    return {p.stem: p for p in sorted(DATA_DIR.glob("*.yaml"))}


Friction = Literal["A", "B"]
"""Paper Sec. 5.1's two table conditions."""
FRICTION_SCENES: dict[str, str] = {"A": "default", "B": "fric_b"}
"""The built-in scene of each: Fric. A is the bare table, Fric. B the table crossed by tape strips of four
frictions."""


def default_scene_path() -> Path:
    """Path of the default scene (``data/default.yaml``)."""
    return DATA_DIR / f"{DEFAULT_SCENE}.yaml"


def load_default_scene() -> Scene:
    """The paper's desk with its six benchmark objects."""
    return load_scene(default_scene_path())


def resolve_scene(name_or_path: str | Path | None) -> Path:
    """``None`` -> the default scene; a built-in name (``"fric_b"``) or a file path -> its path.

    Anything else raises SceneError listing the built-in scenes.
    """
    if name_or_path is None:
        return default_scene_path()
    builtins = builtin_scenes()
    key = str(name_or_path)
    if key in builtins:
        return builtins[key]
    path = Path(key).expanduser()
    if path_is(path, "any"):  # a file, or something load_scene says is wrong (a directory, a link loop)
        return path
    raise SceneError(
        key,
        [f"{key[:300]}: no such scene: not a built-in scene name ({', '.join(builtins)}) and no file at "
         f"{str(safe_resolve(path))[:300]}"],
    )

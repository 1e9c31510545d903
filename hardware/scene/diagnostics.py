"""Turn pydantic validation errors into scene-file problem lines with YAML line numbers.

Each line reads ``<file>:<line>: <field path>: <what is wrong> (got <value>)``, e.g.::

    desk.yaml:14: objects[2] (book).mass: must be > 0 (got -1)

The YAML node tree (``yaml.compose``) gives the lines; the pydantic ``loc`` of each error is walked
through it. Discriminated-union tags that pydantic inserts into ``loc`` (``objects.2.box.mass``) are
dropped by walking the schema's annotations alongside.
"""

from __future__ import annotations

import difflib
import types
import typing
from dataclasses import dataclass
from typing import Annotated, Any, Literal

import yaml
from pydantic import BaseModel, ValidationError

from .checks import PROBLEMS_ERROR_TYPE, Loc
from .schema import SHAPES
from .yamlio import duplicate_keys

__all__ = ["locate", "problems_from_validation_error", "duplicate_key_problems"]


@dataclass(frozen=True)
class _Resolved:
    loc: Loc  # without union tags
    parent: type[BaseModel] | None  # the model holding the last field of loc
    container: Any  # annotation of the value the last loc element indexes into


def _strip(annotation: Any) -> Any:
    while typing.get_origin(annotation) is Annotated:
        annotation = typing.get_args(annotation)[0]
    return annotation


def _is_model(annotation: Any) -> bool:
    return isinstance(annotation, type) and issubclass(annotation, BaseModel)


def _union_member(annotation: Any, tag: Any) -> Any | None:
    """The union member whose Literal discriminator field holds ``tag``, else None."""
    for member in typing.get_args(annotation):
        member = _strip(member)
        if not _is_model(member):
            continue
        for field in member.model_fields.values():
            if typing.get_origin(field.annotation) is Literal and tag in typing.get_args(field.annotation):
                return member
    return None


def _resolve(root: type[BaseModel], raw: Loc) -> _Resolved:
    annotation: Any = root
    parent: type[BaseModel] | None = None
    container: Any = None
    clean: list[str | int] = []
    for part in raw:
        annotation = _strip(annotation)
        origin = typing.get_origin(annotation)
        if origin in (typing.Union, types.UnionType):
            member = _union_member(annotation, part)
            if member is not None:  # a discriminator tag: not part of the file's structure
                annotation = member
                continue
            non_none = [a for a in typing.get_args(annotation) if a is not type(None)]
            if len(non_none) == 1:
                annotation = _strip(non_none[0])
                origin = typing.get_origin(annotation)
            elif isinstance(part, str):  # a member label such as 'float' in an undiscriminated union
                annotation = None
                continue
        container = annotation
        clean.append(part)
        if _is_model(annotation):
            parent = annotation
            field = annotation.model_fields.get(str(part))
            annotation = field.annotation if field else None
        elif origin is list and isinstance(part, int):
            annotation = typing.get_args(annotation)[0]
        elif origin is tuple and isinstance(part, int):
            args = typing.get_args(annotation)
            annotation = args[part] if part < len(args) else None
        else:
            annotation = None
    return _Resolved(tuple(clean), parent, container)


def locate(root: yaml.Node | None, loc: Loc, key_line: bool = False) -> int | None:
    """1-based YAML line of the node at ``loc``; the deepest existing ancestor if it is missing.

    ``key_line``: give the line of the last mapping key itself (for unknown keys).
    """
    node = root
    line = None if root is None else root.start_mark.line + 1
    for part in loc:
        if isinstance(node, yaml.MappingNode):
            match = next(((k, v) for k, v in node.value if str(k.value) == str(part)), None)
            if match is None:
                break
            key, node = match
            line = (key if key_line else node).start_mark.line + 1
        elif isinstance(node, yaml.SequenceNode) and isinstance(part, int) and part < len(node.value):
            node = node.value[part]
            line = node.start_mark.line + 1
        else:
            break
    return line


def _label(data: Any, loc: Loc) -> str:
    """``objects[2] (book).mass``: the field path with list entries named by their ``name``."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
            if isinstance(data, list) and part < len(data):
                data = data[part]
                if isinstance(data, dict) and isinstance(data.get("name"), str) and data["name"].strip():
                    out += f" ({data['name']})"
            else:
                data = None
        else:
            out += f".{part}" if out else str(part)
            data = data.get(part) if isinstance(data, dict) else None
    return out or "<top level>"


def _short(value: Any, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _describe(parent: type[BaseModel] | None, field: Any) -> str:
    if parent is None or not isinstance(field, str) or field not in parent.model_fields:
        return ""
    description = parent.model_fields[field].description
    return f" [{field}: {description}]" if description else ""


def _message(err: dict[str, Any], resolved: _Resolved) -> str:
    kind, ctx, value = err["type"], err.get("ctx") or {}, err.get("input")
    loc, parent = resolved.loc, resolved.parent
    last = loc[-1] if loc else None
    got = f" (got {_short(value)})"
    described = _describe(*_field_of(resolved)) if isinstance(last, int) else _describe(parent, last)
    if kind == "extra_forbidden":
        known = list(parent.model_fields) if parent else []
        close = difflib.get_close_matches(str(last), known, n=1, cutoff=0.5)
        hint = f"did you mean {close[0]!r}? " if close else ""
        return f"unknown key {str(last)!r}; {hint}allowed keys: {', '.join(known)}"
    if kind == "missing":
        if isinstance(last, int) and typing.get_origin(_strip(resolved.container)) is tuple:
            n = len(typing.get_args(_strip(resolved.container)))
            count = len(value) if isinstance(value, list | tuple) else last
            return f"expected {n} values, got {count}: {_short(value)}{described}"
        return f"missing required key {str(last)!r}{described}"
    if kind in ("too_short", "too_long") and ctx.get("field_type") == "Tuple":
        n = ctx.get("min_length", ctx.get("max_length"))
        return f"expected {n} values, got {ctx['actual_length']}: {_short(value)}{described}"
    if kind == "too_short":
        n, actual = ctx["min_length"], ctx["actual_length"]
        return f"needs at least {n} entr{'y' if n == 1 else 'ies'}, got {actual or 'none'}"
    if kind == "union_tag_invalid":
        return f"unknown shape {ctx.get('tag')!r}; allowed shapes: {', '.join(SHAPES)}"
    if kind == "union_tag_not_found":
        return f"missing key 'shape'; allowed shapes: {', '.join(SHAPES)}"
    if kind in ("float_parsing", "float_type", "int_parsing", "int_type"):
        return f"expected a number{got}"
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        op = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<", "less_than_equal": "<="}[kind]
        bound = next(iter(ctx.values()), "?")
        return f"must be {op} {bound}{got}{described}"
    if kind == "finite_number":
        return f"must be a finite number{got}"
    if kind in ("tuple_type", "list_type"):
        return f"expected a list{got}{described}"
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        return f"expected a mapping of keys to values{got}"
    if kind == "string_type":
        return f"expected text{got}"
    if kind == "string_too_short":
        return f"must not be empty{got}{described}"
    if kind == "value_error":
        return err["msg"].removeprefix("Value error, ")
    return f"{err['msg']}{got}"


def _field_of(resolved: _Resolved) -> tuple[type[BaseModel] | None, Any]:
    """(model, field name) of the tuple that an element index in ``resolved.loc`` belongs to."""
    if len(resolved.loc) >= 2 and isinstance(resolved.loc[-2], str):
        return resolved.parent, resolved.loc[-2]
    return None, None


def problems_from_validation_error(
    exc: ValidationError, root_model: type[BaseModel], data: Any, node: yaml.Node | None, source: str
) -> list[str]:
    """One problem line per error in ``exc``, naming ``source``, the line, the field and the value."""
    lines: list[str] = []
    for err in exc.errors():
        if err["type"] == PROBLEMS_ERROR_TYPE:  # cross-field problems, each with its own relative loc
            base = _resolve(root_model, tuple(err["loc"])).loc
            for rel_loc, message in err["ctx"]["problems"]:
                loc = base + tuple(rel_loc)
                lines.append(_line(source, locate(node, loc), _label(data, loc), message))
            continue
        raw = tuple(err["loc"])
        resolved = _resolve(root_model, raw)
        loc = resolved.loc
        if err["type"] in ("union_tag_invalid", "union_tag_not_found"):
            loc = (*loc, "shape")
        elif err["type"] == "missing" and loc and isinstance(loc[-1], int):  # a tuple too short
            loc = loc[:-1]
        key_line = err["type"] == "extra_forbidden"
        lines.append(_line(source, locate(node, loc, key_line), _label(data, loc), _message(err, resolved)))
    return list(dict.fromkeys(lines))


def _line(source: str, line: int | None, label: str, message: str) -> str:
    where = f"{source}:{line}" if line is not None else source
    return f"{where}: {label}: {message}"


def duplicate_key_problems(node: yaml.Node | None, data: Any, source: str) -> list[str]:
    """Mapping keys given twice (PyYAML would silently keep the last one); shared (aliased) nodes are
    looked at once, so the cost is linear in the file's size."""
    return [f"{source}:{d.line}: {_label(data, d.loc)}: duplicate key {d.key!r} (first given on line "
            f"{d.first_line}); give each key once" for d in duplicate_keys(node)]

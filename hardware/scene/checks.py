"""Cross-field checks of a scene: unique names, objects on the table and apart, regions on the table.

Each check returns ``(loc, message)`` pairs, ``loc`` being a field path relative to the model that is
checked (like a pydantic error's ``loc``). :func:`raise_problems` turns them into one pydantic error
whose context keeps the list, so the loader can report each one with its own YAML line.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, NoReturn

import numpy as np
from pydantic_core import PydanticCustomError

from ..errors import SceneError
from .polygon import overlap_depth
from .ranges import OBJECT_SIZE_RANGE_M

if TYPE_CHECKING:
    from .schema import Scene, Table

__all__ = [
    "OVERLAP_TOLERANCE_M",
    "ON_TABLE_TOLERANCE_M",
    "PROBLEMS_ERROR_TYPE",
    "Loc",
    "Problem",
    "format_loc",
    "raise_problems",
    "table_problems",
    "scene_problems",
]

#: Footprints may interpenetrate by this much (m) and still count as touching, not overlapping.
OVERLAP_TOLERANCE_M = 1e-3
#: Footprints may stick out of the table by this much (m), for rounding in the scene file.
ON_TABLE_TOLERANCE_M = 1e-6
#: The pydantic error type that carries a list of problems in ``ctx["problems"]``.
PROBLEMS_ERROR_TYPE = "scene_problems"

Loc = tuple[str | int, ...]
Problem = tuple[Loc, str]


def format_loc(loc: Loc) -> str:
    """``("objects", 2, "mass")`` -> ``"objects[2].mass"``."""
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "<top level>"


def raise_problems(problems: Sequence[Problem]) -> NoReturn:
    """Raise one pydantic error listing ``problems`` (used inside model validators)."""
    summary = "; ".join(f"{format_loc(loc)}: {msg}" for loc, msg in problems)
    raise PydanticCustomError(PROBLEMS_ERROR_TYPE, "{summary}", {"summary": summary, "problems": list(problems)})


def _duplicates(kind: str, entries: list[tuple[str, Loc, str]]) -> list[Problem]:
    """``entries``: (name, loc, owner label). Case-insensitive; entries of the same owner may repeat."""
    seen: dict[str, tuple[str, str]] = {}
    problems = []
    for name, loc, owner in entries:
        key = " ".join(name.lower().split())
        if key in seen and seen[key][1] != owner:
            problems.append((loc, f"{kind} name {name!r} is already used by {seen[key][1]}; names must be unique"))
        else:
            seen.setdefault(key, (name, owner))
    return problems


def table_problems(table: Table) -> list[Problem]:
    """Patches must lie on the table and have unique names."""
    hx, hy = table.size[0] / 2.0, table.size[1] / 2.0
    problems: list[Problem] = []
    for i, patch in enumerate(table.patches):
        lo = np.subtract(patch.center, np.divide(patch.size, 2.0))
        hi = np.add(patch.center, np.divide(patch.size, 2.0))
        out = max(-hx - lo[0], hi[0] - hx, -hy - lo[1], hi[1] - hy)
        if out > ON_TABLE_TOLERANCE_M:
            problems.append(
                (("patches", i), f"friction patch {patch.name!r} (x {lo[0]:.3f}..{hi[0]:.3f}, y {lo[1]:.3f}.."
                 f"{hi[1]:.3f} m) sticks out of the table by {out:.3f} m; the table spans x "
                 f"{-hx:.3f}..{hx:.3f}, y {-hy:.3f}..{hy:.3f} m")
            )
    entries = [(p.name, ("patches", i, "name"), f"patches[{i}] ({p.name})") for i, p in enumerate(table.patches)]
    return problems + _duplicates("patch", entries)


def _off_table(footprint: np.ndarray, hx: float, hy: float) -> tuple[float, str]:
    """How far (m) ``footprint`` sticks out of the table, and past which edge."""
    excess = {
        "+x (far)": footprint[:, 0].max() - hx,
        "-x (robot side)": -hx - footprint[:, 0].min(),
        "+y (left)": footprint[:, 1].max() - hy,
        "-y (right)": -hy - footprint[:, 1].min(),
    }
    edge = max(excess, key=excess.__getitem__)
    return float(excess[edge]), edge


def scene_problems(scene: Scene) -> list[Problem]:
    """Every cross-field problem of ``scene`` (field validation has already passed)."""
    problems: list[Problem] = []
    labels = [f"objects[{i}] ({o.name})" for i, o in enumerate(scene.objects)]
    entries = []
    for i, obj in enumerate(scene.objects):
        entries.append((obj.name, ("objects", i, "name"), labels[i]))
        entries += [(a, ("objects", i, "aliases", k), labels[i]) for k, a in enumerate(obj.aliases)]
    problems += _duplicates("object", entries)
    problems += _duplicates(
        "region", [(r.name, ("regions", i, "name"), f"regions[{i}] ({r.name})") for i, r in enumerate(scene.regions)]
    )
    problems += _duplicates(
        "person", [(p.name, ("people", i, "name"), f"people[{i}] ({p.name})") for i, p in enumerate(scene.people)]
    )

    hx, hy = scene.table.size[0] / 2.0, scene.table.size[1] / 2.0
    table_text = f"the table spans x {-hx:.3f}..{hx:.3f} m, y {-hy:.3f}..{hy:.3f} m"
    footprints: dict[int, np.ndarray] = {}
    for i, obj in enumerate(scene.objects):
        try:
            footprints[i] = obj.footprint()
            lo, hi = obj.local_bounds()
        except SceneError as exc:  # an unreadable mesh file
            problems.append((("objects", i, "mesh"), "; ".join(exc.problems)))
            continue
        extents = hi - lo
        if not (np.all(np.isfinite(extents)) and OBJECT_SIZE_RANGE_M[0] <= extents.min()
                and extents.max() <= OBJECT_SIZE_RANGE_M[1]):
            field = {"compound": "parts", "mesh": "scale"}.get(obj.shape, "size")
            del footprints[i]
            problems.append(
                (("objects", i, field), f"object {obj.name!r} measures {np.round(extents, 4).tolist()} m (x, y, z); "
                 f"each extent must be in {OBJECT_SIZE_RANGE_M[0]:g} .. {OBJECT_SIZE_RANGE_M[1]:g} m, a physically "
                 "sensible object size")
            )
            continue
        out, edge = _off_table(footprints[i], hx, hy)
        if out > ON_TABLE_TOLERANCE_M:
            problems.append(
                (("objects", i, "pose"), f"object {obj.name!r} at {list(obj.pose)} sticks out of the table by "
                 f"{out:.3f} m past the {edge} edge; {table_text}")
            )
        com = np.asarray(obj.com_offset) + (lo + hi) / 2.0
        if np.any(com < lo - 1e-9) or np.any(com > hi + 1e-9):
            problems.append(
                (("objects", i, "com_offset"), f"centre of mass {list(obj.com_offset)} m (from the geometric "
                 f"centre) lies outside the object's bounding box {np.round(lo, 4).tolist()}.."
                 f"{np.round(hi, 4).tolist()} m")
            )

    radius = {i: float(np.linalg.norm(fp - fp.mean(0), axis=1).max()) for i, fp in footprints.items()}
    centre = {i: fp.mean(0) for i, fp in footprints.items()}
    keys = sorted(footprints)
    overlapping: set[int] = set()  # one report per object: a pile of N objects is N - 1 problems, not N^2 / 2
    for a_idx, i in enumerate(keys):
        for j in keys[a_idx + 1 :]:
            if j in overlapping or np.linalg.norm(centre[i] - centre[j]) > radius[i] + radius[j]:
                continue
            depth = overlap_depth(footprints[i], footprints[j])
            if depth > OVERLAP_TOLERANCE_M:
                overlapping.add(j)
                problems.append(
                    (("objects", j, "pose"), f"object {scene.objects[j].name!r} overlaps {labels[i]} by "
                     f"{depth:.3f} m on the table; move one of them (touching is allowed)")
                )

    for i, region in enumerate(scene.regions):
        cx, cy = region.center
        if abs(cx) > hx + ON_TABLE_TOLERANCE_M or abs(cy) > hy + ON_TABLE_TOLERANCE_M:
            problems.append(
                (("regions", i, "center"), f"region {region.name!r} has its centre {list(region.center)} off "
                 f"the table; {table_text}")
            )
    return problems

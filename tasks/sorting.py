"""Structured sorting (paper Sec. 5.5 i): objects to regions by an explicit mapping or a rule.

Rules: ``color`` (one colour per region, colours in scene order), ``category`` (one kind per region),
``size`` (ranked by footprint area x height, largest first, split into as many contiguous groups as
there are regions: the largest go to the first region). Each object gets a free slot in its region
(:func:`tasks.placement.region_slot`), clear of the objects that stay and of the slots already given;
an object already inside its region stays where it is. The goals are unordered: the tidy planner
(:mod:`tasks.planner`) orders them so nothing is pushed through anything else.
"""

from __future__ import annotations

from typing import Literal, get_args

import numpy as np

from hardware.errors import ConfigError
from hardware.scene import Region
from hardware.scene.schema import ObjectBase
from skills.move_goal import MoveGoal

from .goals import SceneState
from .parsing.grounding import _size
from .placement import PlacementConfig, region_slot, target_key

__all__ = ["SORT_RULES", "SortRule", "assign_regions", "sort_goals"]

SortRule = Literal["color", "category", "size"]
SORT_RULES: tuple[str, ...] = get_args(SortRule)


def assign_regions(objects: list[ObjectBase], rule: SortRule, regions: list[Region]) -> dict[str, Region]:
    """Object name -> region under ``rule``; ConfigError when there are more groups than regions."""
    if not regions:
        raise ConfigError("sorting needs regions; the scene has none")
    if rule == "size":
        ranked = sorted(objects, key=_size, reverse=True)
        k = min(len(regions), len(ranked))
        groups = [list(g) for g in np.array_split(np.arange(len(ranked)), k)]
        return {ranked[i].name: regions[gi] for gi, g in enumerate(groups) for i in g}
    if rule not in ("color", "category"):
        raise ConfigError(f"unknown sorting rule {rule!r}; known: {', '.join(SORT_RULES)}")
    keys: list[str] = []
    for o in objects:
        key = str(getattr(o, rule) or "none")
        if key not in keys:
            keys.append(key)
    if len(keys) > len(regions):
        raise ConfigError(f"sorting by {rule} needs {len(keys)} regions ({', '.join(keys)}) but the scene has "
                          f"{len(regions)} ({', '.join(r.name for r in regions)})")
    return {o.name: regions[keys.index(str(getattr(o, rule) or "none"))] for o in objects}


def sort_goals(state: SceneState, objects: list[ObjectBase], mapping: dict[str, Region],
               cfg: PlacementConfig | None = None) -> list[MoveGoal]:
    """Goals that put each of ``objects`` into its region in ``mapping`` (skipping those already there)."""
    cfg = cfg or PlacementConfig()
    def inside(obj: ObjectBase) -> bool:
        return all(mapping[obj.name].contains(p) for p in state.footprint(obj.name))

    moving = {o.name for o in objects if not inside(o)}
    fixed = {n: state.footprint(n) for n in state.scene.object_names if n not in moving}
    goals: list[MoveGoal] = []
    for obj in objects:
        region = mapping[obj.name]
        if obj.name not in moving:
            continue
        spot = region_slot(state.scene, region, obj.local_footprint(), state.pose(obj.name).yaw, fixed, cfg)
        if spot is None:
            raise ConfigError(f"region {region.name!r} has no free place left for {obj.name!r}")
        fixed[target_key(obj.name)] = obj.footprint(spot)
        goals.append(MoveGoal.at(obj.name, spot, f"{obj.name} to {region.name}"))
    return goals

"""Handover (paper Sec. 5.5 ii): a target pose that brings a named part of an object to a person.

"Put the grip of the electric drill into the person's hand": the object is turned so that the part (a
scene-file landmark, object frame) points at the person and slid to the table edge nearest them, so the
part ends as close to the person as the table allows. Without a part the object's centre is brought
there and its yaw is kept.

Maths: with the part at ``l`` (object frame) and the person at ``p`` (table frame), the yaw is
``atan2(p - h) - atan2(l)`` where ``h`` is the table point nearest ``p``; the object's origin starts at
``h - R(yaw) l`` and is then shifted inwards until its outline is ``table_margin_m`` inside the table
edges; if other objects are in the way, the nearest free pose is taken.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hardware.errors import ConfigError
from hardware.geometry import Pose2D
from hardware.scene import Person
from hardware.scene.schema import ObjectBase
from skills.move_goal import MoveGoal

from .goals import ClarificationError, SceneState
from .placement import PlacementConfig, find_free_spot, on_table

__all__ = ["HandoverConfig", "handover_goal"]


@dataclass(frozen=True)
class HandoverConfig:
    edge_margin_m: float = 0.03
    """How far inside the table edge the object's outline stays, m."""
    placement: PlacementConfig = PlacementConfig()


def _nearest_table_point(half: np.ndarray, p: np.ndarray) -> np.ndarray:
    return np.clip(p, -half, half)


def handover_goal(state: SceneState, obj: ObjectBase, person: Person, part: str | None = None,
                  cfg: HandoverConfig | None = None, reserved: dict[str, np.ndarray] | None = None) -> MoveGoal:
    """The goal that hands ``obj`` (by ``part``, a landmark name or alias) to ``person``."""
    cfg = cfg or HandoverConfig()
    scene = state.scene
    if part is not None:
        if not obj.landmarks:
            raise ClarificationError(f"{obj.name!r} has no annotated parts, so it cannot be handed over by its "
                                     f"{part!r}; add `landmarks:` to the scene file", part, [])
        try:
            lm = obj.landmark(part)
        except KeyError:
            names = [n for m in obj.landmarks for n in m.all_names()]
            raise ClarificationError(f"{obj.name!r} has no part {part!r}; its parts: {', '.join(names)}", part,
                                     names) from None
        local = np.asarray(lm.pos, dtype=float)
    else:
        lm, local = None, np.zeros(2)
    half = scene.table.half_extents
    p = np.asarray(person.position, dtype=float)
    h = _nearest_table_point(half, p)
    if lm is not None:
        towards = p - h if np.linalg.norm(p - h) > 1e-6 else p - state.pose(obj.name).xy
        yaw = math.atan2(towards[1], towards[0]) - math.atan2(local[1], local[0])
    else:
        yaw = state.pose(obj.name).yaw
    pose = Pose2D(0.0, 0.0, yaw)
    origin = h - pose.transform_points(local)[0]
    outline = Pose2D(float(origin[0]), float(origin[1]), yaw).transform_points(obj.local_footprint())
    lim = half - cfg.edge_margin_m
    shift = np.zeros(2)
    for k in range(2):
        if outline[:, k].max() > lim[k]:
            shift[k] = lim[k] - outline[:, k].max()
        elif outline[:, k].min() < -lim[k]:
            shift[k] = -lim[k] - outline[:, k].min()
    origin = origin + shift
    target = Pose2D(float(origin[0]), float(origin[1]), yaw)
    if not on_table(scene, obj.footprint(target), cfg.edge_margin_m - 1e-6):
        raise ConfigError(f"{obj.name!r} does not fit on the table's edge towards {person.name!r}")
    others = {n: state.footprint(n) for n in scene.object_names if n != obj.name}
    others.update(reserved or {})
    spot = find_free_spot(scene, obj.local_footprint(), target, others, cfg.placement, max_radius_m=0.3)
    if spot is None:
        raise ConfigError(f"no free place at the table edge near {person.name!r} for {obj.name!r}")
    what = f"its {lm.name} " if lm is not None else ""
    return MoveGoal.at(obj.name, spot, f"hand {obj.name} to {person.name}: {what}towards {person.name}, at the "
                                   "table edge nearest them")

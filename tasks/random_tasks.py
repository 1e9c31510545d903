"""Random tasks on a desk: a layout that moves 2-5 of its objects and a few single commands, all seeded.

:func:`random_tasks` gives, for one desk (:func:`hardware.scene.desks.random_desk`), the layout task and
``commands`` language commands. Every command names its object the way a person would ("the red book")
and is checked to parse before it is kept, so a task fails only for what happens when it runs. Each task
records the objects it names: a run that moves another object towards a goal is a substitution.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from hardware.errors import ConfigError
from hardware.geometry import Pose2D
from hardware.scene import Scene
from hardware.scene.desks import HOME_KEEP_OUT
from hardware.scene.polygon import circle_polygon
from hardware.scene.schema import CylinderObject

from .goals import SceneState
from .layout import Layout
from .parsing import parse_command
from .placement import PlacementConfig, blockers, on_table, target_key

__all__ = ["RandomTask", "TaskKind", "random_layout", "random_tasks"]

TaskKind = Literal["layout", "command"]
DIRECTIONS = ("forward", "back", "to the left", "to the right")
TURNS_DEG = (30, 45, 60, 90)


@dataclass(frozen=True)
class RandomTask:
    """One task on ``scene``: a ``layout`` (``targets``: object -> pose, m and rad) or a ``command``."""

    key: str
    kind: TaskKind
    scene: Scene
    targets: dict[str, Pose2D] = field(default_factory=dict)
    text: str = ""
    named: tuple[str, ...] = ()
    """The objects the task asks to move: a goal for any other object is a substitution."""

    @property
    def layout(self) -> Layout:
        return Layout(self.scene, dict(self.targets))


def random_layout(scene: Scene, rng: np.random.Generator, moves: tuple[int, int] = (2, 5),
                  gap_m: float = 0.03, margin_m: float = 0.04, tries: int = 200) -> dict[str, Pose2D]:
    """Targets for 2-5 objects of ``scene`` (fewer when the desk is small or full): on the table by
    ``margin_m``, ``gap_m`` clear of each other, of the objects that stay and of the table under the hand's home
    pose, 8 cm to 45 cm from the start."""
    names = list(scene.object_names)
    k = min(int(rng.integers(moves[0], moves[1] + 1)), max(1, len(names) - 1))
    movers = [names[i] for i in rng.permutation(len(names))[:k]]
    staying = {n: scene.object(n).footprint() for n in names if n not in movers}
    staying["under the hand's home"] = circle_polygon(*HOME_KEEP_OUT)
    hx, hy = scene.table.half_extents - margin_m
    targets: dict[str, Pose2D] = {}
    for name in movers:
        obj = scene.object(name)
        start = obj.pose2d
        taken = {**staying, **{target_key(n): scene.object(n).footprint(p) for n, p in targets.items()}}
        for _ in range(tries):
            pose = Pose2D(float(rng.uniform(-hx, hx)), float(rng.uniform(-hy, hy)),
                          float(rng.uniform(-math.pi, math.pi)))
            if not 0.08 <= pose.distance_to(start) <= 0.45:
                continue
            outline = obj.footprint(pose)
            if on_table(scene, outline, margin_m) and not blockers(outline, taken, gap_m):
                targets[name] = Pose2D(round(pose.x, 3), round(pose.y, 3), round(pose.yaw, 3))
                break
    return targets


def _command(scene: Scene, rng: np.random.Generator) -> tuple[str, str]:
    """A random command and the object it names."""
    name = scene.object_names[int(rng.integers(len(scene.object_names)))]
    obj = scene.object(name)
    kinds = ["distance", "distance", "beside"] + (["region"] if scene.regions else []) + (
        [] if isinstance(obj, CylinderObject) else ["turn"])
    kind = kinds[int(rng.integers(len(kinds)))]
    if kind == "distance":
        d = int(rng.integers(5, 16))
        return f"move the {name} {d} cm {DIRECTIONS[int(rng.integers(len(DIRECTIONS)))]}", name
    if kind == "region":
        region = scene.regions[int(rng.integers(len(scene.regions)))].name
        return f"move the {name} to {region}", name
    if kind == "turn":
        a = TURNS_DEG[int(rng.integers(len(TURNS_DEG)))]
        sense = " clockwise" if rng.random() < 0.5 else ""
        return f"rotate the {name} by {a} degrees{sense}", name
    others = [n for n in scene.object_names if n != name]
    return f"put the {name} next to the {others[int(rng.integers(len(others)))]}", name


PARSE_MARGIN_GAP_M = 0.04
"""A drawn command is kept when it parses with this placement gap (twice the parser's default): the clearance
its target keeps then leaves 5 mm for the tracker's errors when it is parsed again on the robot's poses."""


def random_tasks(scene: Scene, seed: int, commands: int = 2, tries: int = 20) -> list[RandomTask]:
    """The layout task and ``commands`` single commands of the desk ``scene`` (keys ``<scene>/layout``,
    ``<scene>/command <k>``). Commands that do not parse (no free place beside an object) are drawn again."""
    rng = np.random.default_rng([seed, 29])
    targets = random_layout(scene, rng)
    tasks = [RandomTask(f"{scene.name}/layout", "layout", scene, targets=targets, named=tuple(targets))]
    state = SceneState(scene)
    for k in range(commands):
        for _ in range(tries):
            text, name = _command(scene, rng)
            try:  # with room to spare: at run time it is parsed against tracked poses, millimetres off
                parse_command(text, state, placement=PlacementConfig(gap_m=PARSE_MARGIN_GAP_M))
            except ConfigError:
                continue
            tasks.append(RandomTask(f"{scene.name}/command {k + 1}", "command", scene, text=text, named=(name,)))
            break
    return tasks

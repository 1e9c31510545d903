"""What the DexMove skill keeps while it runs: one run (:class:`RunState`) and one push segment
(:class:`PushState`), and the outcomes that end them."""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from hardware.geometry import Pose2D

from ..move_goal import MoveGoal, Tolerance
from ..observation import History, PoseAverage
from ..perception_source import Neighbours
from .planners import HandPlan

__all__ = ["ContactOutcome", "PushOutcome", "PushState", "RECOVERABLE", "RunState"]

PushOutcome = Literal["success", "slipped", "object_lost", "toppled", "tilting", "lost_contact", "stalled",
                      "leaving_table", "trajectory_end", "near_neighbour", "timeout"]
"""How a push segment ended (:mod:`.checks` decides all but ``near_neighbour``, the push loop's guard on its
next command, and ``timeout``)."""
ContactOutcome = Literal["ok", "none", "tilting"]
"""How establishing contact ended: in contact (or as close as the guarded approach got), no feasible
contact pose, or the descent tipped the object (the hand came down on it)."""
RECOVERABLE: tuple[PushOutcome, ...] = ("lost_contact", "stalled", "slipped", "tilting", "object_lost", "near_neighbour",
                                        "leaving_table")
"""Outcomes after which the skill lifts off and re-establishes contact (within ``max_recoveries``); after
``object_lost`` only once the lifted hand has uncovered the object."""


@dataclass
class RunState:
    """One run of the skill towards ``goal`` from ``start`` (tracked when the run began), clock times in s."""

    start: Pose2D
    goal: MoveGoal
    t0: float
    first_contact_s: float | None = None
    success_s: float | None = None
    """When the object last came within the tolerances (None while outside)."""
    recoveries: int = 0
    corrections: int = 0
    steps: int = 0
    chunks: int = 0
    reason: str = ""
    crowded_by: tuple[str, ...] = ()
    """The neighbours that left the hand no room (a ``crowded`` run)."""
    contact_frames: np.ndarray = field(default_factory=lambda: np.zeros(4))
    """(4,) control steps each finger was in contact."""
    waypoint: Pose2D | None = None
    """The swing detour's waypoint while it is still ahead (:mod:`.swing`), else None."""

    def towards(self, pose: Pose2D, reach_m: float) -> Pose2D:
        """The pose the networks are sent towards with the object at ``pose``: the waypoint until the object
        comes within ``reach_m`` (m) of it (then it is dropped for good), else the goal's pose."""
        if self.waypoint is not None and math.hypot(pose.x - self.waypoint.x, pose.y - self.waypoint.y) <= reach_m:
            self.waypoint = None
        return self.waypoint if self.waypoint is not None else self.goal.pose


@dataclass
class PushState:
    """One push segment of ``run``: the networks' inputs and plan, and what the stop checks remember."""

    run: RunState
    tolerance: Tolerance
    via_waypoint: bool
    """Progress is measured towards the swing waypoint while it is ahead, else towards the goal."""
    history: History
    recent: PoseAverage
    """The last tracked poses, for the success decisions."""
    window: deque[np.ndarray]
    """Per step (n, 5): wrist x, y and object x, y, yaw, for the slip detector."""
    ws_lo: np.ndarray
    ws_hi: np.ndarray
    """(3,) the arm's workspace, 1 mm inside: a predicted wrist position is held within it."""
    footprint_local: np.ndarray | None = None
    """(K, 2) the object's outline in its own frame (m), for the table-edge check; None without a scene model."""
    table_half_m: np.ndarray | None = None
    """(2,) half the table's extents (m)."""
    neighbours: Neighbours | None = None
    """The other objects where they stood when the segment began: what the next hand command keeps clear of."""
    plan: HandPlan | None = None
    forces: np.ndarray | None = None
    """(T_f, 4) the planned G of ``plan``'s chunk, indentation per finger (m), for telemetry."""
    k: int = 0
    """The next step of ``plan`` to execute."""
    target: np.ndarray = field(default_factory=lambda: np.zeros(3, np.float32))
    """(3,) the target (x, y, yaw) shown to the networks this step."""
    abduction: np.ndarray = field(default_factory=lambda: np.zeros(16))
    """(16,) rad: the self-collision reflex's offset of the hand commands."""
    planned_cmd: np.ndarray | None = None
    """(16,) rad: the last hand command as planned, before the safety layers (the training label)."""
    no_contact_s: float = 0.0
    lost_s: float = 0.0
    within_since: float | None = None
    best_progress: float = math.inf
    last_progress_s: float = 0.0
    error_m: float = 0.0
    """This step's distance to the goal (position plus 0.1 m per radian of yaw), for telemetry."""

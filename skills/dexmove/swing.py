"""The swing detour: a long, flat object turned far over a short distance goes by way of a waypoint.

Pushing a keyboard or a book through a large turn while barely moving it is where DexMove fails most
(keyboard and book, turns of 30-90 deg over less than 15 cm: 40 % success on 240 trials of four seeds,
against 90 % or more over longer distances with the same turns): the fingers have to orbit the object's
centre, and they slide off its edge. Turning *while travelling* works, so such a goal is reached in two
legs: out to a waypoint with half the turn, then on to the target with the rest.

The waypoint lies on the perpendicular bisector of the start-target segment, each leg ``leg_m`` long
(for a goal in place it is ``leg_m`` from the start towards ``toward``), and carries half the turn
(:func:`swing_waypoints`, pure geometry). :func:`plan_swing` decides when to swing and checks that the
waypoint is on the table, in the workspace and clear of other objects.
"""

from __future__ import annotations

import math

import numpy as np

from hardware.errors import ConfigError
from hardware.geometry import Pose2D, wrap_angle
from hardware.rig import Rig
from hardware.scene.polygon import near_polyline

from ..move_goal import MoveGoal, check_move_goal
from ..observation import Observation
from ..perception_source import neighbour_cloud, object_cloud
from .config import MoveConfig

__all__ = ["SWING_NEIGHBOUR_MARGIN_M", "plan_swing", "swing_waypoints"]

SWING_NEIGHBOUR_MARGIN_M = 0.05
"""The detour keeps other objects this far (m) beyond half the object's length from its legs."""


def swing_waypoints(start: Pose2D, target: Pose2D, leg_m: float,
                    toward: tuple[float, float] = (0.0, 0.0)) -> list[Pose2D]:
    """The two candidate waypoints (one on each side of the start-target line), the one nearer
    ``toward`` (x, y m, e.g. the workspace centre) first. Positions in metres, yaw in radians: the start's
    yaw plus half the (wrapped) turn. An empty list when the goal is already ``2 * leg_m`` or more away
    (no detour needed) or ``leg_m`` is not positive."""
    if leg_m <= 0:
        return []
    a = np.array([start.x, start.y])
    b = np.array([target.x, target.y])
    d = b - a
    dist = float(np.linalg.norm(d))
    if dist >= 2 * leg_m:
        return []
    mid = (a + b) / 2
    if dist > 1e-6:
        normal = np.array([-d[1], d[0]]) / dist
    else:  # in place: out towards ``toward`` (any direction when the start is on it)
        to = np.asarray(toward, float) - a
        n = float(np.linalg.norm(to))
        normal = to / n if n > 1e-6 else np.array([1.0, 0.0])
    height = math.sqrt(max(leg_m ** 2 - (dist / 2) ** 2, 0.0))
    yaw = wrap_angle(start.yaw + wrap_angle(target.yaw - start.yaw) / 2)
    points = [mid + height * normal, mid - height * normal]
    points.sort(key=lambda p: float(np.linalg.norm(p - np.asarray(toward, float))))
    return [Pose2D(float(p[0]), float(p[1]), yaw) for p in points]


def plan_swing(rig: Rig, name: str, obs: Observation, goal: MoveGoal, cfg: MoveConfig,
               recording: bool = False) -> Pose2D | None:
    """The waypoint for moving ``name`` (tracked as in ``obs``) to ``goal``, or None when the goal does not
    call for a detour (see ``MoveConfig.swing_min_turn_rad``), no waypoint is clear, or the run is
    ``recording`` (recorded push segments are labelled with the goal's target, never a waypoint's)."""
    start = obs.obj_pose2d
    turn = abs(wrap_angle(goal.yaw - start.yaw))
    if recording or goal.yaw_free or turn < cfg.swing_min_turn_rad:
        return None
    if math.hypot(goal.x - start.x, goal.y - start.y) >= cfg.swing_max_distance_m:
        return None
    length = _length(object_cloud(rig, name, obs, seed=cfg.seed)[:, :2])
    if length is None or length < cfg.swing_min_length_m:
        return None
    ws = rig.arm.workspace
    centre = (np.asarray(ws.lower_m, float)[:2] + np.asarray(ws.upper_m, float)[:2]) / 2
    neighbours = neighbour_cloud(rig, name, seed=cfg.seed)[:, :2]
    reach = length / 2 + SWING_NEIGHBOUR_MARGIN_M
    a, b = np.array([start.x, start.y]), np.array([goal.x, goal.y])
    for w in swing_waypoints(start, goal.pose, cfg.swing_leg_m, toward=(float(centre[0]), float(centre[1]))):
        try:
            check_move_goal(rig, MoveGoal(object=name, x=w.x, y=w.y, yaw=w.yaw))
        except ConfigError:
            continue
        if len(neighbours) and near_polyline(neighbours, np.array([a, [w.x, w.y], b]), reach).any():
            continue
        return w
    return None


def _length(xy: np.ndarray) -> float | None:
    """The longest horizontal extent (m) of the points ``xy`` (N, 2), along their principal axis; None for
    fewer than three points."""
    if len(xy) < 3:
        return None
    xy = xy - xy.mean(axis=0)
    axis = np.linalg.svd(xy, full_matrices=False)[2][0]
    return float(np.ptp(xy @ axis))

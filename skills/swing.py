"""The swing detour: a long, flat object turned far over a short distance goes by way of a waypoint.

Pushing a keyboard or a book through a large turn while barely moving it is where DexMove fails most
(keyboard and book, turns of 30-90 deg over less than 15 cm: 40 % success on 240 trials of four seeds,
against 90 % or more over longer distances with the same turns): the fingers have to orbit the object's
centre, and they slide off its edge. Turning *while travelling* works, so such a goal is reached in two
legs: out to a waypoint with half the turn, then on to the target with the rest.

The waypoint lies on the perpendicular bisector of the start-target segment, each leg ``leg_m`` long
(for a goal in place it is ``leg_m`` from the start towards ``toward``), and carries half the turn. This
module is pure geometry; :class:`skills.move_object_to_pose.MoveObjectToPose` decides when to swing and
checks that the waypoint is on the table, in the workspace and clear of other objects.
"""

from __future__ import annotations

import math

import numpy as np

from hardware.geometry import Pose2D

from .move_goal import wrap_angle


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

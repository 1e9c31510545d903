"""Physically sensible ranges of hardware-configuration numbers (checked when a rig config is loaded).

A hardware config must not be able to switch a safety limit off: an infinite workspace box, a gain of
1e12 or a NaN base pose all pass a plain "is it a number" check. Every number in the file is finite and
inside the range below; the reasons come from the reference facts (Franka FR3 kinematics,
the Allegro V4 stock driver).

==============================  ==================  ==================================================
value                           range               why
==============================  ==================  ==================================================
workspace box corners           <= 1.4 m from       the FR3 reaches 0.855 m from its joint-2 axis
                                joint 2's axis      (0.333 m above the base, placed by
                                                    ``arm.base_in_table``); 1.4 m adds the hand and a
                                                    box drawn round the table the arm stands at (the
                                                    example rig's table-sized box reaches 1.32 m). A
                                                    larger box limits nothing the arm can do.
workspace lower z               >= -0.1 m           the wrist cannot go below the table top
arm base position               within 3 m of the   the arm stands at the table
                                table centre
wrist-in-flange offset          <= 0.3 m            an adapter plate is tens of millimetres
camera position                 within 5 m          a room-sized rig
marker position on its object   <= 1 m              half the largest object (2 m)
rest height of a tracked object 0 .. 1 m            half the largest object
rotation angles (rpy_deg)       -360 .. 360 deg     one turn
Allegro Kp                      0 .. 10000          2.5 x the stock 4000 counts/rad: beyond, the PD law
                                counts/rad          only saturates the PWM limits (<= 675 counts) and the
                                                    fingers chatter
Allegro Kd                      0 .. 1000           3.3 x the stock 150-300 counts s/rad, same reason
                                counts s/rad
Allegro zero offsets            -30 .. 30 deg       under half the narrowest joint range (the spread
                                                    joints' +-0.57 rad = +-32.7 deg): a calibration
                                                    further off measured something else
==============================  ==================  ==================================================
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from ..geometry import Pose3D

__all__ = [
    "FR3_REACH_M",
    "FR3_SHOULDER_HEIGHT_M",
    "MAX_BASE_DISTANCE_M",
    "MAX_CAMERA_DISTANCE_M",
    "MAX_KD_PWM_S_PER_RAD",
    "MAX_KP_PWM_PER_RAD",
    "MAX_MARKER_OFFSET_M",
    "MAX_MOUNT_OFFSET_M",
    "MAX_REST_HEIGHT_M",
    "MAX_RPY_DEG",
    "MAX_WORKSPACE_REACH_M",
    "MAX_ZERO_OFFSET_DEG",
    "MIN_WORKSPACE_Z_M",
    "workspace_reach_problem",
]

FR3_REACH_M = 0.855
"""Maximum reach of the Franka FR3 from its joint-2 axis (franka_fr3 facts sheet)."""
FR3_SHOULDER_HEIGHT_M = 0.333
"""Height of the FR3's joint-2 axis above its base (d1)."""
MAX_WORKSPACE_REACH_M = 1.4
MIN_WORKSPACE_Z_M = -0.1
MAX_BASE_DISTANCE_M = 3.0
MAX_MOUNT_OFFSET_M = 0.3
MAX_CAMERA_DISTANCE_M = 5.0
MAX_MARKER_OFFSET_M = 1.0
MAX_REST_HEIGHT_M = 1.0
MAX_RPY_DEG = 360.0
MAX_KP_PWM_PER_RAD = 10_000.0
MAX_KD_PWM_S_PER_RAD = 1_000.0
MAX_ZERO_OFFSET_DEG = 30.0


def workspace_reach_problem(lower_m: tuple[float, float, float], upper_m: tuple[float, float, float],
                            base_in_table: Pose3D) -> str | None:
    """Why the workspace box (table frame, m) is not a limit for an FR3 at ``base_in_table``, or None."""
    shoulder = base_in_table.transform_points(np.array([[0.0, 0.0, FR3_SHOULDER_HEIGHT_M]]))[0]
    corners = np.array(list(itertools.product(*zip(lower_m, upper_m, strict=True))), dtype=float)
    dist = np.array([math.hypot(*(c - shoulder)) for c in corners])  # no overflow warning for huge boxes
    worst = int(np.argmax(dist))
    if dist[worst] > MAX_WORKSPACE_REACH_M:
        return (f"the corner {np.round(corners[worst], 3).tolist()} m is {dist[worst]:.2f} m from the arm's joint-2 "
                f"axis at {np.round(shoulder, 3).tolist()} m (arm.base_in_table); the FR3 reaches {FR3_REACH_M} m, "
                f"so a workspace corner may be at most {MAX_WORKSPACE_REACH_M} m from it (hardware/drivers/limits.py)")
    return None

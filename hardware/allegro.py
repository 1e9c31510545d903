"""Allegro Hand V4 (right) facts shared by the real driver and the simulated hand.

Joint order is the real hand's: index j0-j3, middle j0-j3, ring j0-j3, thumb j0-j3 (CAN finger index
0 = index, 1 = middle, 2 = ring, 3 = thumb); within a finger, base (spread/roll) to tip.
Limits (rad) are the URDF limits with the 0.1 rad safety margin the stock driver applies; they are
also the ranges of the simulated hand's joints and position actuators.
"""

from __future__ import annotations

import numpy as np

FINGERS: tuple[str, ...] = ("index", "middle", "ring", "thumb")
"""Finger names in hardware order; F = 4."""

FINGER_PREFIX: dict[str, str] = {"index": "ff", "middle": "mf", "ring": "rf", "thumb": "th"}

NUM_FINGERS = 4
JOINTS_PER_FINGER = 4
NUM_JOINTS = 16
"""J in the paper's notation (A_hand in R^J)."""

JOINT_NAMES: tuple[str, ...] = tuple(
    f"{FINGER_PREFIX[f]}_j{k}" for f in FINGERS for k in range(JOINTS_PER_FINGER)
)
"""``ff_j0 ... th_j3``; index i is hardware joint ``joint_{i}.0``."""

_FINGER_LOWER = [-0.47, -0.196, -0.174, -0.227]
_FINGER_UPPER = [0.47, 1.61, 1.709, 1.618]
_THUMB_LOWER = [0.263, -0.105, -0.189, -0.162]
_THUMB_UPPER = [1.396, 1.163, 1.644, 1.719]

JOINT_LOWER_RAD = np.array(_FINGER_LOWER * 3 + _THUMB_LOWER)
"""(16,) lower joint limits (rad)."""
JOINT_UPPER_RAD = np.array(_FINGER_UPPER * 3 + _THUMB_UPPER)
"""(16,) upper joint limits (rad)."""

ABDUCTION_JOINTS: tuple[tuple[int, ...], ...] = ((0,), (4,), (8,), (12, 13))
"""Per finger (index, middle, ring, thumb): the A_hand indices that move it sideways (``*_j0``; the
thumb's rotation ``th_j0`` and ``th_j1``), the joints that bring adjacent fingers together."""

MAX_JOINT_SPEED_RAD_S = 7.0
"""URDF velocity limit (rad/s), the same for every joint."""

HOME_POSE_RAD = np.deg2rad([0, -10, 45, 45, 0, -10, 45, 45, 5, -5, 50, 45, 60, 25, 15, 45]).astype(float)
"""The stock driver's home pose, (16,) rad."""

ZERO_POSE_RAD = np.clip(np.zeros(NUM_JOINTS), JOINT_LOWER_RAD, JOINT_UPPER_RAD)
"""The flattened neutral "zero" pose of Appx. A.3.2 (thumb clipped into its range), (16,) rad."""

FINGERTIP_RADIUS_M = 0.012
"""r in eq. (4): radius of the tactile fingertip's curved elastomer (m)."""

FINGERS_DOWN_QUAT = np.array([0.0, 1.0, 0.0, 0.0])
"""Wrist orientation (w, x, y, z), table frame: fingers pointing down (-z), palmar side facing +x
(180 deg about x). Rotate it about z to face another heading."""
PUSH_POSTURE_RAD = np.clip(np.deg2rad([0, 10, 10, 5] * 3 + [40, 10, 10, 10]), JOINT_LOWER_RAD, JOINT_UPPER_RAD)
"""(16,) rad: nearly straight fingers, thumb tucked: with the fingers down, the fingertip pads face the
palmar side (the scripted pushes of the dry run and the demonstration expert)."""
PUSH_POSTURE_TIP_DROP_M = 0.226
"""In :data:`PUSH_POSTURE_RAD` with the fingers down: how far (m) the fingertip cap centres hang below the wrist."""
PUSH_POSTURE_TIP_FORWARD_M = 0.035
"""... and how far (m) they sit ahead of the wrist, on the palmar side."""


def finger_joint_slice(finger: str | int) -> slice:
    """Slice of the 16-vector holding one finger's 4 joints."""
    i = FINGERS.index(finger) if isinstance(finger, str) else int(finger)
    return slice(JOINTS_PER_FINGER * i, JOINTS_PER_FINGER * (i + 1))


def clip_to_limits(q: np.ndarray) -> np.ndarray:
    """Clip a (16,) joint vector (rad) into the limits."""
    return np.clip(np.asarray(q, dtype=float), JOINT_LOWER_RAD, JOINT_UPPER_RAD)


TORQUE_PER_PWM_NM = 1.0 / 1200.0
"""Approximate joint torque (N m) per PWM count for the V4 hand (``tau_cov_const`` = 1200)."""

MAX_PWM_COUNTS = np.array([375, 675, 450, 285] * 3 + [525, 405, 270, 270], dtype=float)
"""(16,) per-joint PWM limits of the stock V4 driver."""

MAX_TORQUE_NM = MAX_PWM_COUNTS * TORQUE_PER_PWM_NM
"""(16,) approximate per-joint torque limits (N m) derived from the PWM limits."""

"""Kinematic and dynamic facts of the Franka FR3 arm, and its forward kinematics in pure numpy.

Numbers come from ``shared/reference/franka_fr3.md`` (Franka's modified Denavit-Hartenberg parameters, as
in Craig's convention: ``T_{i-1,i} = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(q_i) Tz(d_i)``). Lengths are metres,
angles radians. Nothing here imports MuJoCo, so a real driver can use the forward kinematics too.

Frames: ``link0`` is the arm's base (z up, on the mounting surface); ``link i`` (i = 1..7) sits on joint i
with its z axis along that joint's axis; the ``flange`` frame is ``FLANGE_OFFSET_M`` along link7's z.
"""

from __future__ import annotations

import math

import numpy as np

N_JOINTS = 7

MDH_A_M = (0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088)
"""a_{i-1} for joints 1..7 (m): offset along the previous link's x axis."""
MDH_D_M = (0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0)
"""d_i for joints 1..7 (m): offset along the joint's own z axis."""
MDH_ALPHA_RAD = (0.0, -math.pi / 2, math.pi / 2, math.pi / 2, -math.pi / 2, math.pi / 2, math.pi / 2)
"""alpha_{i-1} for joints 1..7 (rad): twist about the previous link's x axis."""
FLANGE_OFFSET_M = 0.107
"""The flange (hand mounting face) along link7's z axis (m), no rotation."""

JOINT_LOWER_RAD = np.array([-2.7437, -1.7837, -2.9007, -3.0421, -2.8065, 0.5445, -3.0159])
JOINT_UPPER_RAD = np.array([2.7437, 1.7837, 2.9007, -0.1518, 2.8065, 4.5169, 3.0159])
"""Joint ranges, shape (7,) (rad)."""
TORQUE_LIMIT_NM = np.array([87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0])
VELOCITY_LIMIT_RAD_S = np.array([2.62, 2.62, 2.62, 2.62, 5.26, 4.18, 5.26])
"""Datasheet joint velocity limits, shape (7,) (rad/s); not enforced by the simulated servos."""
HOME_RAD = (0.0, 0.0, 0.0, -1.5708, 0.0, 1.5708, -0.7853)
"""Home posture (the reference model's keyframe), 7 joint angles (rad)."""

LINK_MASS_KG = (2.927, 2.936, 2.245, 2.616, 2.327, 1.817, 0.627)
"""Masses of link1..link7 (kg). The base (link0) is fixed to its mount, so its mass never matters."""
MOVING_MASS_KG = float(sum(LINK_MASS_KG))
"""15.495 kg: everything that joint 1 carries, without a hand."""

KP_NM_PER_RAD = (4500.0, 4500.0, 3500.0, 3500.0, 2000.0, 2000.0, 2000.0)
"""Position-servo stiffness per joint (N m/rad); the servo damping is kp / 10 (N m s/rad)."""
DAMPING_NMS_PER_RAD = (0.21,) * 7
"""Passive joint damping (N m s/rad). The reference lists 0.21 for joints 1-4 and gives no other value for
joints 5-7; the model it describes uses one default for every joint, so 0.21 applies to all seven."""
ARMATURE_KGM2 = (0.195, 0.195, 0.195, 0.195, 0.074, 0.074, 0.074)
"""Reflected rotor inertia per joint (kg m^2)."""
FRICTIONLOSS_NM = (1.137, 1.137, 1.137, 1.137, 0.763, 0.44, 0.248)
"""Dry friction per joint (N m)."""


def mdh_transform(a_m: float, alpha_rad: float, theta_rad: float, d_m: float) -> np.ndarray:
    """One modified-DH link transform ``Rx(alpha) Tx(a) Rz(theta) Tz(d)``, shape (4, 4)."""
    ca, sa = math.cos(alpha_rad), math.sin(alpha_rad)
    ct, st = math.cos(theta_rad), math.sin(theta_rad)
    return np.array([
        [ct, -st, 0.0, a_m],
        [st * ca, ct * ca, -sa, -sa * d_m],
        [st * sa, ct * sa, ca, ca * d_m],
        [0.0, 0.0, 0.0, 1.0],
    ])


def fr3_link_transforms(q: np.ndarray) -> np.ndarray:
    """Poses of link1..link7 and the flange in the base (link0) frame for joint angles ``q`` (7,) (rad);
    shape (8, 4, 4), the flange last."""
    q = np.asarray(q, dtype=float).reshape(-1)
    if q.shape != (N_JOINTS,):
        raise ValueError(f"fr3_link_transforms: expected 7 joint angles, got shape {q.shape}")
    out = np.empty((N_JOINTS + 1, 4, 4))
    t = np.eye(4)
    for i in range(N_JOINTS):
        t = t @ mdh_transform(MDH_A_M[i], MDH_ALPHA_RAD[i], float(q[i]), MDH_D_M[i])
        out[i] = t
    out[N_JOINTS] = t @ mdh_transform(0.0, 0.0, 0.0, FLANGE_OFFSET_M)
    return out


def fr3_forward_kinematics(q: np.ndarray, base_in_parent: np.ndarray | None = None) -> np.ndarray:
    """Flange pose for joint angles ``q`` (7,) (rad), shape (4, 4), translation in metres.

    In the base (link0) frame, or in the base's parent frame when ``base_in_parent`` (4, 4) is given
    (for example :func:`hardware.models.fr3.fr3_base_transform` of a config: the table frame).
    """
    flange = fr3_link_transforms(q)[-1]
    return flange if base_in_parent is None else np.asarray(base_in_parent, dtype=float) @ flange


def rpy_matrix(rpy_rad: tuple[float, float, float]) -> np.ndarray:
    """Rotation ``Rz(yaw) Ry(pitch) Rx(roll)`` for ``rpy_rad = (roll, pitch, yaw)`` (rad), shape (3, 3)."""
    r, p, y = (float(v) for v in rpy_rad)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return rz @ ry @ rx

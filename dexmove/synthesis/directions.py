"""Feasible push directions (Sec. 3.1.2): translate the locked hand along planar directions in MuJoCo.

From a valid contact, the hand (fingers held at the contact posture) is moved by ``test_distance_m``
along a direction at ``speed_m_s`` through the world's speed-limited wrist servo. The direction is
admissible when every contact finger keeps touching the object in at least ``min_contact_fraction`` of
the frames, the object travels at least ``min_progress`` of the hand's displacement along it, it stays
upright, and the hand does not collide with itself. Directions are drawn over the half-circle facing
the contact (within 80 deg of the push heading, stratified with jitter): moving the hand away from
the touching fingertips cannot keep contact, so those directions are not simulated. The object's yaw
drift in the test is kept: it says which way this contact turns the object.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hardware.geometry import Pose2D, Pose3D, wrap_angle

from .config import DirectionConfig
from .contact import Contact
from .instances import ObjectInstance
from .simulation import UnitWorld

HALF_SPREAD_RAD = math.radians(80.0)
MAX_TILT_RAD = 0.35


@dataclass
class Direction:
    angle: float
    """Heading of the direction (rad, table frame)."""
    yaw_rate: float
    """Object yaw change per metre of hand travel seen in the test (rad/m)."""
    progress: float
    """Object displacement along the direction / hand displacement."""


def sample_angles(rng: np.random.Generator, heading: float, n: int) -> np.ndarray:
    """``n`` headings (rad) stratified over ``heading`` +- 80 deg."""
    edges = np.linspace(-HALF_SPREAD_RAD, HALF_SPREAD_RAD, n + 1)
    return heading + edges[:-1] + rng.uniform(0, 1, n) * np.diff(edges)


def test_direction(uw: UnitWorld, inst: ObjectInstance, contact: Contact, angle: float,
                   cfg: DirectionConfig) -> Direction | None:
    """Simulate one direction; the :class:`Direction` when admissible, else None."""
    w = uw.world
    uw.place(Pose2D(0.0, 0.0, inst.yaw_rad), contact.wrist, contact.a_hand)
    u = np.array([math.cos(angle), math.sin(angle), 0.0])
    dt = w.control_period_s
    frames = max(2, int(math.ceil(cfg.test_distance_m / (cfg.speed_m_s * dt))))
    touching = np.zeros(4)
    p0, yaw0, _ = uw.object_pose()
    yaw_prev, yaw_acc = yaw0, 0.0
    for k in range(1, frames + 1):
        s = min(cfg.test_distance_m, k * cfg.speed_m_s * dt)
        w.set_wrist_target(Pose3D(contact.wrist.position + s * u, contact.wrist.quat))
        w.step_control()
        touching += uw.tip_contacts()
        p, yaw, tilt = uw.object_pose()
        yaw_acc += wrap_angle(yaw - yaw_prev)
        yaw_prev = yaw
        if tilt > MAX_TILT_RAD or uw.self_collision():
            return None
        if k % 6 == 0:  # early out: a finger that has lost the object for long cannot make the fraction
            lost = k - touching[contact.touching]
            if np.any(lost > (1 - cfg.min_contact_fraction) * frames):
                return None
    frac = touching / frames
    progress = float((p - p0) @ u) / cfg.test_distance_m
    if np.any(frac[contact.touching] < cfg.min_contact_fraction) or progress < cfg.min_progress:
        return None
    return Direction(float(angle), yaw_acc / cfg.test_distance_m, progress)


def feasible_directions(rng: np.random.Generator, uw: UnitWorld, inst: ObjectInstance, contact: Contact,
                        cfg: DirectionConfig) -> tuple[list[Direction], int]:
    """Admissible directions of one contact and the number tested."""
    out = []
    angles = sample_angles(rng, contact.heading, cfg.samples)
    for a in angles:
        d = test_direction(uw, inst, contact, float(a), cfg)
        if d is not None:
            out.append(d)
    return out, len(angles)

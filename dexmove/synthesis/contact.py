"""Hand-object contact establishment (Sec. 3.1.1, eq. 1-2).

Per candidate: a wrist pose behind the object (fingers down, palmar side facing a random push heading,
random lateral offset, fingertip height at mid-height of the object or lower, yaw and tilt jitter) and
a pre-contact finger posture. Each fingertip's displacement ``d`` to its nearest surface point is
computed; fingers within reach close in along ``d`` until the cap touches (target P_TIP = surface point
- r d / |d|), with ``d_hat = d / |d| + epsilon`` as the direction L_region aligns d_TIP with.
:meth:`HandIK.solve_contact` gives the joints. A candidate is kept when at least ``min_fingers`` tips
reach their targets within ``tol_m`` and the physics world reports no self-collision and no
penetration (hand-object, hand-table) deeper than ``max_penetration_m``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hardware import allegro
from hardware.geometry import Pose2D, Pose3D, axis_angle_to_quat, quat_mul

from ..hand_model.ik import HandIK
from .config import ContactConfig
from .instances import ObjectInstance
from .simulation import UnitWorld

R_TIP = allegro.FINGERTIP_RADIUS_M
PRE_POSTURE_RAD = allegro.clip_to_limits(np.deg2rad([0, 10, 10, 5] * 3 + [40, 10, 10, 10]))
"""Nearly straight fingers, thumb tucked: the pre-contact posture (the dry run's push posture)."""
PRE_FLEX_RAD = (np.deg2rad([5.0, 5.0, 0.0]), np.deg2rad([35.0, 30.0, 25.0]))
"""Extra flexion (low, high) of joints j1-j3 of index, middle and ring drawn per candidate (rad): a
flexed finger can still reach forward to the surface."""


@dataclass
class Contact:
    """A valid contact, object at ``(0, 0, instance.yaw_rad)`` (table frame, m, rad)."""

    wrist: Pose3D
    a_hand: np.ndarray
    """(16,) rad."""
    qpos: np.ndarray
    """(23,) kinematic-hand qpos (wrist + A_hand)."""
    tips: np.ndarray
    """P_TIP_0 (4, 3)."""
    touching: np.ndarray
    """(4,) bool: fingers in contact."""
    surface: np.ndarray
    """(4, 3) nearest surface point of each fingertip."""
    normals: np.ndarray
    """(4, 3) n: unit vector from the contact point to the fingertip (eq. 5)."""
    d_hat: np.ndarray
    """(4, 3) the perturbed directions of eq. (2)."""
    heading: float
    """Push heading (rad): the mean of -n of the touching fingers on the table plane."""
    ik_error_m: float
    align_cos: np.ndarray = field(default_factory=lambda: np.ones(4))


@dataclass
class ContactStats:
    candidates: int = 0
    few_fingers: int = 0
    ik_miss: int = 0
    penetration: int = 0
    self_collision: int = 0
    valid: int = 0

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def _to_table(inst: ObjectInstance, p_obj: np.ndarray) -> np.ndarray:
    c, s = math.cos(inst.yaw_rad), math.sin(inst.yaw_rad)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    return p_obj @ R.T + np.array([0.0, 0.0, inst.rest_z_m])


def _to_object(inst: ObjectInstance, p: np.ndarray) -> np.ndarray:
    c, s = math.cos(inst.yaw_rad), math.sin(inst.yaw_rad)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    return (p - np.array([0.0, 0.0, inst.rest_z_m])) @ R


def nearest_surface(inst: ObjectInstance, points: np.ndarray) -> np.ndarray:
    """Nearest surface points (N, 3), table frame, of the instance at its origin pose."""
    return _to_table(inst, inst.geometry.closest(_to_object(inst, points)))


def _entry(polygon: np.ndarray, origin: np.ndarray, direction: np.ndarray) -> float:
    """Smallest t with ``origin + t direction`` inside the convex CCW ``polygon`` (K, 2) (Cyrus-Beck);
    the polygon's nearest point to ``origin`` along ``direction`` when the line misses it."""
    t_lo, t_hi = -np.inf, np.inf
    for a, b in zip(polygon, np.roll(polygon, -1, axis=0), strict=True):
        e = b - a
        normal = np.array([e[1], -e[0]])  # outward for CCW
        den = float(normal @ direction)
        num = float(normal @ (a - origin))
        if abs(den) < 1e-12:
            if num < 0:
                return float(np.min(polygon @ direction))
            continue
        t = num / den
        if den < 0:
            t_lo = max(t_lo, t)
        else:
            t_hi = min(t_hi, t)
    return float(t_lo) if t_lo <= t_hi else float(np.min(polygon @ direction))


@dataclass
class Candidate:
    """A sampled wrist pose with its pre-contact posture and each fingertip's pre-contact point."""

    wrist: Pose3D
    a_pre: np.ndarray
    """(16,) rad."""
    pre_tips: np.ndarray
    """(4, 3): the fingertips at the sampled height, from which ``d`` is measured (table frame, m)."""
    heading: float


def sample_candidate(rng: np.random.Generator, inst: ObjectInstance, ik: HandIK, cfg: ContactConfig) -> Candidate:
    """A candidate behind the object for a random push heading (see the module docstring)."""
    heading = float(rng.uniform(-math.pi, math.pi))
    u = np.array([math.cos(heading), math.sin(heading)])
    v = np.array([-u[1], u[0]])
    foot = inst.obj.footprint(Pose2D(0.0, 0.0, inst.yaw_rad))
    half_w = float(np.max(np.abs(foot @ v)))
    lateral = float(rng.uniform(-1, 1)) * cfg.lateral_fraction * half_w
    back = -_entry(foot, lateral * v, u)
    height = max(cfg.min_tip_height_m, float(rng.uniform(*cfg.tip_height_range)) * inst.geometry.height_m)
    standoff = float(rng.uniform(*cfg.standoff_range_m))
    yaw = heading + float(rng.uniform(-cfg.yaw_jitter_rad, cfg.yaw_jitter_rad))
    tilt = float(rng.uniform(-cfg.tilt_jitter_rad, cfg.tilt_jitter_rad))
    # fingers down, palmar +x of the wrist turned to `yaw`, then leaned about the wrist's lateral axis
    q = quat_mul(axis_angle_to_quat([0.0, 0.0, yaw]), allegro.FINGERS_DOWN_QUAT)
    q = quat_mul(q, axis_angle_to_quat([0.0, tilt, 0.0]))
    a = PRE_POSTURE_RAD.copy()
    flex = rng.uniform(PRE_FLEX_RAD[0], PRE_FLEX_RAD[1])
    for f in range(3):
        a[4 * f] += rng.uniform(-0.1, 0.1)
        a[4 * f + 1:4 * f + 4] += flex + rng.uniform(-0.05, 0.05, 3)
    a = allegro.clip_to_limits(a)
    local_tips = ik.hand.tips(ik.hand.qpos_of(Pose3D(np.zeros(3), q), a))
    front = local_tips[:3].mean(0)
    goal = np.array([*(-(back + standoff + R_TIP) * u + lateral * v), height])
    pos = goal - front
    for _ in range(20):  # back off until every pre-contact point is outside the object
        pre = local_tips + pos
        pre[:3, 2] = height + rng.normal(0.0, 0.002, 3)
        if np.all(inst.geometry.distance(_to_object(inst, pre)) > R_TIP + 1e-3):
            break
        pos = pos - np.array([*(0.01 * u), 0.0])
    return Candidate(Pose3D(pos, q), a, pre, heading)


SELF_COLLISION_M = 1e-4
"""Any hand-hand penetration deeper than this (m) is a self-collision."""


def classify_placement(uw: UnitWorld, obj_pose: Pose2D, wrist: Pose3D, a_hand: np.ndarray, cfg: ContactConfig) -> str:
    """``ok``, ``self_collision`` or ``penetration`` for the hand placed at ``wrist`` / ``a_hand`` with
    the object at ``obj_pose``, from the physics world's contacts."""
    uw.place(obj_pose, wrist, a_hand)
    env_pen, self_pen = uw.hand_penetration()
    if self_pen > SELF_COLLISION_M:
        return "self_collision"
    if env_pen > cfg.max_penetration_m:
        return "penetration"
    return "ok"


def establish_contacts(rng: np.random.Generator, inst: ObjectInstance, uw: UnitWorld, ik: HandIK,
                       cfg: ContactConfig) -> tuple[list[Contact], ContactStats]:
    """Sample ``cfg.candidates`` candidates, keep the valid ones, best first (most fingers, then IK error)."""
    stats = ContactStats()
    found: list[Contact] = []
    obj0 = Pose2D(0.0, 0.0, inst.yaw_rad)
    for _ in range(cfg.candidates):
        stats.candidates += 1
        cand = sample_candidate(rng, inst, ik, cfg)
        surf = nearest_surface(inst, cand.pre_tips)
        d = surf - cand.pre_tips
        dist = np.linalg.norm(d, axis=1)
        unit = d / np.maximum(dist, 1e-9)[:, None]
        # a finger is sent to the surface when it is within reach and the contact is on a side face
        touching = (dist - R_TIP <= cfg.reach_m) & (dist > 1e-4) & (np.abs(unit[:, 2]) < 0.5)
        eps = rng.normal(0.0, cfg.direction_noise_std, (4, 3))
        d_hat = unit + eps
        if touching.sum() < cfg.min_fingers:
            stats.few_fingers += 1
            continue
        targets = surf - R_TIP * unit
        touching &= targets[:, 2] >= cfg.min_tip_height_m - 1e-3  # the cap must clear the table
        if touching.sum() < cfg.min_fingers:
            stats.few_fingers += 1
            continue
        res = ik.solve_contact(cand.wrist, cand.a_pre, targets, d_hat, touching, cfg.w_pinch, cfg.ik_iterations)
        reached = touching & (res.tip_error_m <= cfg.tol_m)
        if reached.sum() < cfg.min_fingers:
            stats.ik_miss += 1
            continue
        _, a_hand = ik.hand.split(res.qpos)
        verdict = classify_placement(uw, obj0, cand.wrist, a_hand, cfg)
        if verdict != "ok":
            setattr(stats, verdict, getattr(stats, verdict) + 1)
            continue
        tips = ik.hand.tips(res.qpos)
        surf = nearest_surface(inst, tips)
        n = tips - surf
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-9)
        push = -n[reached, :2].mean(0)
        stats.valid += 1
        found.append(Contact(
            wrist=cand.wrist, a_hand=a_hand, qpos=res.qpos, tips=tips, touching=reached, surface=surf,
            normals=n, d_hat=d_hat,
            heading=float(math.atan2(push[1], push[0])) if np.linalg.norm(push) > 1e-6 else cand.heading,
            ik_error_m=float(res.tip_error_m[reached].max()), align_cos=res.align_cos,
        ))
    found.sort(key=lambda c: (-int(c.touching.sum()), c.ik_error_m))
    return found[: cfg.keep], stats

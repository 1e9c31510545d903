"""A scripted pushing expert for simulated demonstrations (``dexmove record demo --sim``).

Built on the dry run's approach (:mod:`dexmove_app.dryrun`, :data:`hardware.allegro.PUSH_POSTURE_RAD`): fingers down, pads facing the push
direction; the hand is placed behind the object, descends, and pushes it ``distance_m`` along the
heading ``heading_rad`` (about +x, away from the robot) at ``speed_m_s``. A lateral ``offset_m`` of the
contact from the object's centre line makes it turn a little (off-centre contact), which gives the
demonstrations some yaw, and a random extra flexion of each finger and a hand yaw relative to the heading change which fingertips touch. Every parameter is drawn from a seeded generator per work unit
(:func:`sample_push`), so a unit id reproduces its episode.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from hardware import allegro
from hardware.geometry import Pose2D, Pose3D, axis_angle_to_quat, quat_mul
from hardware.scene.schema import Scene


@dataclass(frozen=True)
class PushPlan:
    """One scripted push (m, rad, m/s)."""

    object: str
    start_offset: tuple[float, float, float]
    """(dx, dy, dyaw) applied to the object's scene pose before the episode."""
    heading_rad: float
    distance_m: float
    offset_m: float
    speed_m_s: float
    flex_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Extra MCP flexion of the index, middle and ring fingers (rad)."""
    hand_yaw_rad: float = 0.0
    """Yaw of the hand relative to the heading: the fingertip row meets the object obliquely."""
    lead_finger: int = 1
    """Finger (0 index, 1 middle, 2 ring) aimed at the contact point."""
    standoff_m: float = 0.02
    tip_height_m: float = 0.015

    def to_dict(self) -> dict:
        return asdict(self)


FINGER_LATERAL_M = (-0.0547, 0.0, 0.0547)
"""Lateral offsets (m, along the hand's +y with fingers down) of the index, middle and ring fingertips
from the wrist in the push posture (measured in the simulator)."""

PUSHABLE_CATEGORIES = ("toy", "keyboard", "mouse", "book", "can")


def sample_push(scene: Scene, rng: np.random.Generator, objects: tuple[str, ...] | None = None) -> PushPlan:
    """A random push of one of the scene's objects (or of ``objects``)."""
    names = objects or tuple(o.name for o in scene.objects if o.category in PUSHABLE_CATEGORIES)
    name = names[int(rng.integers(len(names)))]
    obj = scene.object(name)
    half_width = 0.5 * float(np.ptp(obj.local_footprint()[:, 1]))
    return PushPlan(
        object=name,
        start_offset=(float(rng.uniform(-0.02, 0.02)), float(rng.uniform(-0.02, 0.02)),
                      float(rng.uniform(-0.25, 0.25))),
        heading_rad=float(rng.uniform(-0.35, 0.35)),
        distance_m=float(rng.uniform(0.05, 0.12)),
        offset_m=float(rng.uniform(-0.5, 0.5) * min(half_width, 0.06)),
        speed_m_s=float(rng.uniform(0.05, 0.09)),
        flex_rad=tuple(float(v) for v in rng.uniform(0.0, 0.15, 3)),
        hand_yaw_rad=float(rng.uniform(-0.4, 0.4)),
        lead_finger=int(rng.integers(3)),
    )


def push_geometry(plan: PushPlan, footprint: np.ndarray, centre_xy: np.ndarray) -> dict:
    """Wrist poses of the push: ``above``, ``start`` (at push height behind the object) and ``end``.

    ``footprint`` (K, 2): the object's outline at its current pose (table frame)."""
    h = np.array([np.cos(plan.heading_rad), np.sin(plan.heading_rad)])
    lat = np.array([-h[1], h[0]])
    back = float(np.min((footprint - centre_xy) @ h))
    tip = centre_xy + h * (back - plan.standoff_m - allegro.FINGERTIP_RADIUS_M) + lat * plan.offset_m
    yaw = plan.heading_rad + plan.hand_yaw_rad
    palm = np.array([np.cos(yaw), np.sin(yaw)])
    side = np.array([-palm[1], palm[0]])
    wrist = tip - palm * allegro.PUSH_POSTURE_TIP_FORWARD_M - side * FINGER_LATERAL_M[plan.lead_finger]
    quat = quat_mul(axis_angle_to_quat([0.0, 0.0, yaw]), allegro.FINGERS_DOWN_QUAT)
    z_push = plan.tip_height_m + allegro.PUSH_POSTURE_TIP_DROP_M
    end = wrist + h * (plan.standoff_m + plan.distance_m)
    return {"above": Pose3D(np.array([wrist[0], wrist[1], z_push + 0.06]), quat),
            "start": Pose3D(np.array([wrist[0], wrist[1], z_push]), quat),
            "end": Pose3D(np.array([end[0], end[1], z_push]), quat),
            "goal": Pose2D(float(centre_xy[0] + h[0] * plan.distance_m), float(centre_xy[1] + h[1] * plan.distance_m),
                           0.0),
            "posture": allegro.clip_to_limits(allegro.PUSH_POSTURE_RAD + np.bincount([1, 5, 9], plan.flex_rad, 16))}

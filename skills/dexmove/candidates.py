"""Which of the contact policy's K candidates to use (Appx. A.3.2: "the feasible one").

A candidate is feasible when its wrist is inside the arm's workspace, its fingertips stay above the table
and, given the perceived object cloud, its palm and finger links stay clear of the object (fingertips may
press in a little: that is the contact). Among the feasible ones, those the arm can hold at the contact
pose and above it (``Arm.reachable``: on an arm with a kinematic model, such as the FR3, its joint limits
and links) come first, then those whose wrist the arm can follow, in one posture branch, as it carries
the object to the push's end (``Arm.can_follow``). When none is reachable the push is still tried (the arm clamps what it cannot reach).
The candidate nearest the median of what is left is used - a mode of the policy's distribution.
"""

from __future__ import annotations

import math

import numpy as np

from dexmove.hand_model import hand_clearance
from hardware.geometry import Pose2D, Pose3D
from hardware.rig import Rig

from ..perception_source import Neighbours, hand_touches
from .config import MoveConfig
from .planners import ContactCandidate

__all__ = ["MAX_WRIST_TO_TIP_M", "TIP_HEIGHT_ALLOWANCE_M", "approach_pose", "carried", "crowding",
           "guard_passes", "hand_keeps_clear", "pick_contact"]

MAX_WRIST_TO_TIP_M = 0.24
"""Upper bound of the wrist-to-fingertip distance (m): a candidate whose wrist is lower than this above the
table, with the fingers pointing down, would drive the fingertips into it."""
TIP_HEIGHT_ALLOWANCE_M = 0.06
"""Bent fingers reach less far down than :data:`MAX_WRIST_TO_TIP_M`: the tip-height test allows this much."""


def pick_contact(rig: Rig, cands: np.ndarray, cfg: MoveConfig, cloud: np.ndarray | None = None,
                 neighbours: np.ndarray | None = None,
                 carry: tuple[Pose2D, Pose2D] | None = None,
                 fragile: np.ndarray | None = None) -> ContactCandidate | None:
    """The candidate to use among ``cands`` (K, 25) hand vectors - or, when none of the reachable ones is
    collision free with the object ``cloud`` (N, 3), the one least deep in it (flat objects often leave no
    candidate clear of their top surface's noisy points); None when none is reachable. Given ``neighbours``
    (M, 3), the other objects' points, the candidates whose hand keeps ``neighbour_clearance_m`` from them
    (``fragile_clearance_m`` from those flagged in ``fragile`` (M,)) come first, then those the push guard
    lets start (:func:`guard_passes`), then those not :func:`crowding` a fragile part; given ``carry`` (the
    object's pose now and at the push's end), those whose wrist the arm can follow as it is carried along
    with the object come first."""
    feasible, colliding = [], []
    for row in np.asarray(cands, dtype=float):
        if not np.all(np.isfinite(row)):
            continue
        c = ContactCandidate.from_vector(row)
        if not _reachable(rig, c, cfg):
            continue
        depth = _collision_depth(c, cloud, cfg)
        if depth is None:
            feasible.append(row)
        else:
            colliding.append((depth, row))
    if not feasible and colliding:
        feasible = [min(colliding, key=lambda pc: pc[0])[1]]
    if not feasible:
        return None
    if neighbours is not None and len(neighbours):
        feasible = _roomiest(feasible, neighbours, np.zeros(len(neighbours), bool) if fragile is None
                             else np.asarray(fragile, bool), cfg)
    if len(feasible) > 1:
        feasible = [r for r in feasible if _arm_holds(rig, ContactCandidate.from_vector(r), cfg)] or feasible
    if carry is not None and len(feasible) > 1:
        feasible = [r for r in feasible if _carries(rig, ContactCandidate.from_vector(r), carry)] or feasible
    arr = np.stack(feasible)
    med = np.median(arr, axis=0)
    return ContactCandidate.from_vector(arr[int(np.argmin(np.linalg.norm(arr - med, axis=1)))])


def _reachable(rig: Rig, c: ContactCandidate, cfg: MoveConfig) -> bool:
    """Wrist in the workspace, fingertips (fingers along the wrist's +z) not below the table."""
    if not rig.arm.workspace.contains(c.wrist_pos):
        return False
    lowest_tip_z = c.wrist_pos[2] - MAX_WRIST_TO_TIP_M * max(0.0, -float(c.wrist_rotation[2, 2]))
    return lowest_tip_z >= cfg.min_tip_height_m - TIP_HEIGHT_ALLOWANCE_M


def approach_pose(contact: Pose3D, cfg: MoveConfig) -> Pose3D:
    """Where the descent to the ``contact`` wrist pose starts: ``approach_clearance_m`` above it."""
    return Pose3D(contact.position + np.array([0.0, 0.0, cfg.approach_clearance_m]), contact.quat)


def _arm_holds(rig: Rig, c: ContactCandidate, cfg: MoveConfig) -> bool:
    """The arm can hold the wrist at the contact pose and at :func:`approach_pose` above it."""
    pose = c.wrist_pose
    return rig.arm.reachable(pose) and rig.arm.reachable(approach_pose(pose, cfg))


CARRY_PATH_POINTS = 4
"""Poses after the contact pose at which :func:`_carries` checks the carried wrist's path."""


def _carries(rig: Rig, c: ContactCandidate, carry: tuple[Pose2D, Pose2D]) -> bool:
    """The arm can follow the wrist from the contact pose as it is carried along with the object to the
    push's end (the object's pose interpolated), without a joint-space move (``Arm.can_follow``)."""
    start, end = carry
    path = [c.wrist_pose] + [carried(c.wrist_pose, start, start.interpolate(end, k / CARRY_PATH_POINTS))
                             for k in range(1, CARRY_PATH_POINTS + 1)]
    return rig.arm.can_follow(path)


def carried(wrist: Pose3D, start: Pose2D, end: Pose2D) -> Pose3D:
    """``wrist`` (table frame) moved rigidly with an object going from ``start`` to ``end`` (planar)."""
    return end.compose(start.inverse()).to_pose3d().compose(wrist)


def _collision_depth(c: ContactCandidate, cloud: np.ndarray | None, cfg: MoveConfig) -> float | None:
    """None when the hand at ``c`` keeps clear of ``cloud`` (or there is nothing to check), else how deep it
    reaches into it and the table, summed (m)."""
    if cloud is None or not len(cloud) or not math.isfinite(cfg.max_link_penetration_m):
        return None
    table = -np.inf if cfg.table_clearance_m is None else cfg.table_clearance_m
    pen = hand_clearance().penetration(c.qpos, cloud, table)
    if pen.links_m > cfg.max_link_penetration_m or pen.tips_m > cfg.max_tip_penetration_m or pen.table_m > 0.0:
        return pen.links_m + pen.tips_m + pen.table_m
    return None


def guard_passes(qpos: np.ndarray, points: np.ndarray, fragile: np.ndarray, cfg: MoveConfig) -> bool:
    """Whether the push guard lets the hand at ``qpos`` (23,) go on beside the neighbours' ``points`` (M, 3):
    it keeps ``push_neighbour_clearance_m`` from them and ``fragile_clearance_m`` from the ``fragile`` (M,)
    ones (always, with the guard off)."""
    if cfg.push_neighbour_clearance_m is None or not len(points):
        return True
    return hand_keeps_clear(qpos, points, fragile, cfg.push_neighbour_clearance_m, cfg.fragile_clearance_m)


def _roomiest(rows: list[np.ndarray], points: np.ndarray, fragile: np.ndarray, cfg: MoveConfig) -> list[np.ndarray]:
    """The candidate rows (25,) of the first non-empty class: those keeping ``neighbour_clearance_m`` (and
    ``fragile_clearance_m``) from the neighbours' ``points``, those :func:`guard_passes` lets start, those
    that do not come within ``push_neighbour_clearance_m`` of a fragile one (:func:`crowding`); all of them when none qualifies."""
    unowned = Neighbours(points, fragile)
    tests = [lambda q: guard_passes(q, points, fragile, cfg), lambda q: not _crowding(q, unowned, cfg)]
    if cfg.neighbour_clearance_m is not None:
        tests.insert(0, lambda q: hand_keeps_clear(q, points, fragile, cfg.neighbour_clearance_m,
                                                   cfg.fragile_clearance_m))
    for test in tests:
        kept = [r for r in rows if test(ContactCandidate.from_vector(r).qpos)]
        if kept:
            return kept
    return rows


def crowding(c: ContactCandidate, around: Neighbours, cfg: MoveConfig) -> tuple[str, ...]:
    """The neighbours the hand at contact ``c`` comes within ``push_neighbour_clearance_m`` of where a touch
    could tip them over (:meth:`~skills.perception_source.Neighbours.crowded_by`); empty when there is none or
    the guard is off (a flat neighbour never crowds the hand: a finger resting on a keyboard's edge tips
    nothing over)."""
    return _crowding(c.qpos, around, cfg)


def _crowding(qpos: np.ndarray, around: Neighbours, cfg: MoveConfig) -> tuple[str, ...]:
    if cfg.push_neighbour_clearance_m is None or not len(around.points):
        return ()
    return around.crowded_by(qpos, cfg.push_neighbour_clearance_m)


def hand_keeps_clear(qpos: np.ndarray, points: np.ndarray, fragile: np.ndarray, margin_m: float,
                     fragile_margin_m: float) -> bool:
    """Whether the hand at ``qpos`` (23,) - wrist position, quaternion, A_hand - keeps ``margin_m`` from
    ``points`` (M, 3) and ``max(margin_m, fragile_margin_m)`` from those flagged ``fragile`` (M,): links and
    fingertips alike (m)."""
    for mask, margin in ((~fragile, margin_m), (fragile, max(margin_m, fragile_margin_m))):
        if np.any(mask) and hand_touches(qpos, points[mask], margin):
            return False
    return True

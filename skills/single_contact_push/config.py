"""Settings and postures of the single-contact pusher (metres, seconds, radians)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hardware import allegro
from hardware.errors import ConfigError

from ..move_goal import SuccessRule
from ..tipping import ASSUMED_FRICTION

__all__ = ["FINGER", "INDEX_TIP_IN_WRIST_M", "POKE_POSTURE_RAD", "SingleContactPushConfig"]

POKE_POSTURE_RAD = allegro.clip_to_limits(np.deg2rad([0, 10, 10, 5] + [0, 90, 90, 60] * 2 + [40, 10, 10, 10]))
"""(16,) rad: index straight, middle and ring curled up (their tips ~16 cm above the index tip), thumb tucked."""
INDEX_TIP_IN_WRIST_M = np.array([0.0348, 0.055, 0.2249])
"""Index fingertip centre P_TIP in the wrist frame in :data:`POKE_POSTURE_RAD` (m); a test pins it to the hand
model. With the fingers down it sits 22.5 cm below the wrist and 3.5 cm ahead of it, on the palmar side."""
FINGER = 0
"""The pushing finger: the index (hardware order)."""
STALL_MOVE_M = 0.002
STALL_TURN_RAD = 0.01
"""A stroke whose object moved less than these (m, rad) over ``stall_steps`` steps is stuck."""


@dataclass(frozen=True)
class SingleContactPushConfig:
    """Tuning of the single-contact pusher (metres, seconds, radians)."""

    push_speed_m_s: float = 0.08
    """Fingertip speed while pushing."""
    move_speed_m_s: float = 0.22
    """Fingertip speed for the approach moves (the arm limits it to 0.25 m/s anyway)."""
    tip_height_m: float = 0.015
    """Height of the fingertip centre above the table while pushing."""
    clearance_m: float = 0.05
    """Clearance of the fingertip over the tallest object when moving between contacts."""
    standoff_m: float = 0.02
    """Gap between fingertip surface and object before a stroke starts."""
    press_m: float = 0.015
    """How far inside the object the fingertip aims while pushing (it drives the object at push speed)."""
    max_stroke_m: float = 0.30
    """Longest fingertip travel of one stroke."""
    max_heading_change_rad: float = 0.6
    """Re-approach when the needed push direction turns more than this from the wrist's heading."""
    rotate_above_frac: float = 0.6
    """Rotate while the yaw error exceeds this fraction of the yaw tolerance."""
    translate_above_frac: float = 0.5
    """Translate while the position error exceeds this fraction of the position tolerance."""
    min_lever_m: float = 0.01
    """Shortest useful lever for a rotation push; shapes without one (cylinders) are only translated."""
    contact_loss_m: float = 0.03
    """End the stroke when the fingertip is this far from the object's outline (it slid off)."""
    min_face_m: float = 0.03
    """Footprint edges at least this long are faces a translation pushes flat-on; shorter ones are curve."""
    push_cone_rad: float = 0.35
    """Translation pushes stay within this angle of the pushed face's inward normal (see clamp_to_face)."""
    yaw_steer_m_per_rad: float = 0.15
    """Translation pushes shift the contact sideways by this much per radian of yaw error (steering the yaw), at
    most; for objects whose base turns more easily, less (``yaw_steer_radii_per_rad``)."""
    yaw_steer_radii_per_rad: float = 1.3
    """... and at most this many of the object's pivot radii (:attr:`skills.tipping.TipModel.pivot_radius_m`,
    the base's mean distance from its centre of mass) per radian: the same offset turns a small base far
    more. The 0.15 m/rad suits a keyboard (pivot radius 11.9 cm); on a 3.2 x 4.8 cm LEGO stack (1.7 cm) it
    shifted the push 1.5 cm for a 7 deg error, and each translation stroke turned the stack 35-40 deg."""
    yaw_steer_max_frac: float = 0.5
    """... by at most this fraction of the object's half-width."""
    tip_friction: float = ASSUMED_FRICTION
    """Object-table friction the tipping test assumes (:mod:`skills.tipping`): a stroke direction that would
    tip the object with it is turned to the nearest one that would not."""
    tip_margin_m: float = 0.003
    """Margin of the tipping test: the centre of mass stays this much more inside the leading edge (m)."""
    tip_max_turn_rad: float = math.radians(80.0)
    """Farthest a translation stroke is turned from the way to the target to keep the object upright."""
    stall_steps: int = 20
    """End a stroke when the object moved less than :data:`STALL_MOVE_M` and :data:`STALL_TURN_RAD` over this
    many control steps."""
    timeout_s: float = 45.0
    """Time-out of the whole run."""
    max_strokes: int = 24
    """Strokes (approach + push) before giving up."""
    lost_timeout_s: float = 0.5
    """Fail when the tracker has not seen the object for this long (a stroke goes on with the last pose)."""
    lost_contact_s: float = 1.5
    """While the fingertip touches the object a stroke goes on this long with its dead-reckoned pose (moving
    with the wrist: :meth:`skills.observation.Observer.dead_reckon`) when the hand hides its markers; the
    stroke then ends and the hand lifts, which uncovers them."""
    max_tilt_rad: float = 0.5
    """Fail when the object tilts more than this (toppled)."""
    neighbour_clearance_m: float | None = -0.005
    """The run ends ``crowded`` (:data:`skills.base.CROWDED_REASON`), before the hand moves there, when a
    commanded hand pose - the descent to a stroke's start, each step of a stroke - comes this close to the
    part of another object where a touch could tip it over (:attr:`skills.perception_source.Neighbours.fragile`;
    the objects where the tracker saw them when the run began). Negative: reaches that far into it, a graze
    that moves it a few millimetres at most. The curled fingers' knuckles ride about 11 cm above the
    fingertip, level with a tall can's upper half: on random desks they knocked cans over. At 0 the pusher
    refused to put the small can beside the large one in the built-in sorting task (its index finger 2 mm
    into the can's model at the end), which it does without tipping it. None: no guard."""
    success_rule: SuccessRule = "paper"
    """The success rule of the verification (:func:`skills.move_goal.tolerance`)."""

    def __post_init__(self) -> None:
        for name in ("push_speed_m_s", "move_speed_m_s", "tip_height_m", "press_m", "max_stroke_m", "timeout_s",
                     "lost_timeout_s", "lost_contact_s", "max_heading_change_rad"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(f"SingleContactPushConfig.{name} must be a positive number, got {v!r}")
        if self.tip_height_m < allegro.FINGERTIP_RADIUS_M:
            raise ConfigError(f"SingleContactPushConfig.tip_height_m must be >= the fingertip radius "
                              f"{allegro.FINGERTIP_RADIUS_M} m (else it digs into the table), got {self.tip_height_m}")
        if self.max_strokes < 1:
            raise ConfigError(f"SingleContactPushConfig.max_strokes must be >= 1, got {self.max_strokes}")

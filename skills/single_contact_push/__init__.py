"""Single-contact pushing baseline: one fingertip pushes the object to a planar pose with a planner.

It stands in for the paper's gripper baselines (CORN, DyWA; Sec. 5.1): a single contact point, no
learned model, closed loop on the tracked object pose at 30 Hz. The hand holds a fixed posture - the
index finger straight down, the other fingers and the thumb curled away - and the arm moves the index
fingertip (P_TIP, radius r = 12 mm) in a horizontal plane 15 mm above the table.

**Planner.** Each *stroke* starts from the tracked pose and the remaining error:

* *rotate* (yaw error above ``rotate_above_frac`` of its tolerance): a contact point on the object's
  footprint with the inward push direction ``u = -n`` (n: the smoothed outward normal there) whose
  lever ``(p - c) x u`` turns the object the right way; among those, the one with the longest lever
  that also pushes towards the target. The fingertip then follows that point, fixed in the object
  frame, pressing inward, until the yaw error is small, changes sign or the stroke is too long.
* *translate*: push through the centre of friction (the footprint's centroid) along the direction
  from the object to the target; every step re-aims (lateral steering) so the contact stays on the
  line from the target through the current centroid, and the press depth shrinks with the remaining
  distance so the object stops on the target instead of overshooting.

A stroke ends when its goal is met, the needed push direction turns more than
``max_heading_change_rad`` from the wrist's heading, or contact is lost; the hand then *re-approaches*
(lift, move above the new contact, turn the wrist, descend). The skill stops on success (verified
after the fingertip backs off), on time-out, when the object is lost or topples, and on stale sensors
(``StaleSensorError`` from the watchdogs).

Phases: ``perceive`` (read the tracker, plan), ``contact`` (approach), ``push`` (one stroke), ``verify``.
Modules: :mod:`.config` (settings, postures), :mod:`.planner` (strokes), :mod:`.skill` (execution); the
footprint geometry is :mod:`hardware.scene.polygon`, the sensing the skills' :class:`~skills.observation.Observer`.
Metrics: ``pos_err_m``, ``yaw_err_rad``, ``yaw_err_deg``, ``time_s`` (first contact to the end, as in the
paper), ``contact_time_s``, ``self_collision``, ``retries`` (re-approaches after the first), ``strokes``.
"""

from .config import INDEX_TIP_IN_WRIST_M, POKE_POSTURE_RAD, SingleContactPushConfig
from .planner import Stroke, StrokePlanner
from .skill import Outcome, SingleContactPush

__all__ = ["INDEX_TIP_IN_WRIST_M", "POKE_POSTURE_RAD", "Outcome", "SingleContactPush", "SingleContactPushConfig",
           "Stroke", "StrokePlanner"]

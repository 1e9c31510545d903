"""Physical validation (Sec. 3.1.2): replay a plan open-loop at 30 Hz in MuJoCo and record it.

Frame 0 is the contact: object at rest at the start, wrist and fingers at the planned contact pose.
Each later frame commands the planned wrist pose (the speed-limited servo) and joint targets, steps
one control period and records what was measured: A_hand, P_hand, the wrist pose, the object pose
(yaw unwrapped), and from the simulated tactile fingertips (:class:`SimTactileModel`, no noise) the
field V, the indentation G and the contact point C in each fingertip frame.

Success (Sec. 5.1): final position error <= max(``pos_tol_fraction`` x commanded displacement,
``pos_tol_min_m``), absolute yaw error <= max(``yaw_tol_fraction`` x commanded rotation,
``yaw_tol_min_rad``), no hand self-collision at any frame, and the object still upright.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hardware.geometry import Pose2D, Pose3D, mat_to_rot6d, wrap_angle
from hardware.sim import SimTactileModel

from .config import ReplayConfig
from .simulation import UnitWorld
from .trajectory import Plan


@dataclass
class Replay:
    arrays: dict[str, np.ndarray]
    """Measured step-arrays of the schema (T, ...)."""
    final_error: np.ndarray
    """(2,) position error (m), absolute yaw error (rad)."""
    success: bool
    reason: str
    """``ok``, ``position``, ``yaw``, ``self_collision`` or ``toppled``."""


def replay(uw: UnitWorld, plan: Plan, target: Pose2D, cfg: ReplayConfig, allow_abort: bool = False) -> Replay | None:
    """Run ``plan`` and judge it against ``target`` (table frame). With ``allow_abort``, None when the
    object left its planned path so far that the replay cannot succeed (saves the rest of it)."""
    w = uw.world
    T = plan.num_frames
    start = Pose2D(*plan.obj_path[0])
    uw.place(start, plan.wrist_pose(0), plan.a_hand()[0])
    tactile = SimTactileModel(w)
    rec = {
        "a_hand": np.empty((T, 16), np.float32), "p_hand": np.empty((T, 16, 3), np.float32),
        "wrist_pos": np.empty((T, 3), np.float32), "wrist_rot6d": np.empty((T, 6), np.float32),
        "obj_pose": np.empty((T, 3), np.float32), "contact_pos": np.zeros((T, 4, 3), np.float32),
        "in_contact": np.zeros((T, 4), bool), "force": np.zeros((T, 4), np.float32),
        "tactile": np.zeros((T, 4, 33, 4), np.float16),
    }
    yaw_unwrapped = start.yaw
    self_hit = False
    toppled = False
    a_plan = plan.a_hand()
    commanded = float(np.hypot(target.x - start.x, target.y - start.y))
    rotation = abs(target.yaw - start.yaw)
    pos_tol = max(cfg.pos_tol_fraction * commanded, cfg.pos_tol_min_m)
    yaw_tol = max(cfg.yaw_tol_fraction * rotation, cfg.yaw_tol_min_rad)
    abort_pos = cfg.abort_factor * pos_tol + 0.02
    abort_yaw = cfg.abort_factor * yaw_tol + math.radians(10.0)
    for t in range(T):
        if t > 0:
            w.set_wrist_target(plan.wrist_pose(t))
            w.set_hand_targets(a_plan[t])
            w.step_control()
        pos, yaw, tilt = uw.object_pose()
        yaw_unwrapped += wrap_angle(yaw - yaw_unwrapped)
        wp: Pose3D = w.wrist_pose()
        rec["a_hand"][t] = w.hand_positions()
        rec["p_hand"][t] = w.hand_joint_positions()
        rec["wrist_pos"][t] = wp.position
        rec["wrist_rot6d"][t] = mat_to_rot6d(wp.rotation)
        rec["obj_pose"][t] = (pos[0], pos[1], yaw_unwrapped)
        for f, r in enumerate(tactile.readings()):
            rec["tactile"][t, f] = r.field
            rec["force"][t, f] = r.depth_m
            rec["in_contact"][t, f] = r.in_contact
            if r.in_contact:
                rec["contact_pos"][t, f] = r.contact_point
        self_hit = self_hit or uw.self_collision()
        toppled = toppled or tilt > cfg.max_tilt_rad
        if allow_abort and t % 5 == 4:
            off_pos = float(np.hypot(pos[0] - plan.obj_path[t, 0], pos[1] - plan.obj_path[t, 1]))
            off_yaw = abs(yaw_unwrapped - float(plan.obj_path[t, 2]))
            if self_hit or toppled or off_pos > abort_pos or off_yaw > abort_yaw:
                return None
    final = rec["obj_pose"][-1].astype(float)
    pos_err = float(np.hypot(final[0] - target.x, final[1] - target.y))
    yaw_err = abs(float(final[2] - target.yaw))
    pos_ok = pos_err <= pos_tol
    yaw_ok = yaw_err <= yaw_tol
    reason = ("self_collision" if self_hit else "toppled" if toppled else "position" if not pos_ok
              else "yaw" if not yaw_ok else "ok")
    return Replay(rec, np.array([pos_err, yaw_err], np.float32), reason == "ok", reason)

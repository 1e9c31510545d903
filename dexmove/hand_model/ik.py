"""Inverse kinematics of the hand with mink: eq. (1)-(2) (contact) and eq. (7)-(8) (trajectory).

Both problems run on the kinematic hand of :mod:`.kinematics` (a free 6-DoF wrist and the
16 finger joints) and are solved by mink's differential IK (a QP per Gauss-Newton step, DAQP backend,
joint limits as inequality constraints):

* **Contact, eq. (1)-(2)**: the wrist is frozen (an equality constraint on its 6 DoFs); per contact
  finger a position-only ``FrameTask`` on the ``{f}_tip`` site (the FK error towards P_TIP) and
  ``L_region`` as an ``AxisAlignTask``: the site's local +z axis, which is d_TIP = P_TIP - P_DIP
  of the distal link, aligned with d_hat, with cost ``w_pinch``. Only the pointing is constrained
  (rank 2), the roll about d_hat stays free, as in eq. (2). Free fingers keep their posture.
* **Trajectory, eq. (7)-(8)**: per frame, all four fingertips to their planned positions; ``L_wrist``
  as a ``FrameTask`` on ``hand_root`` towards the previous frame's wrist pose (position cost
  ``w_wrist_pos``, orientation cost ``w_wrist_rot``: a penalty on wrist motion, so fingers move first),
  and a weak posture task. Frame t starts from frame t-1's solution, so a couple of steps per frame
  suffice. The wrist-only variant (Appx. A.5.3) freezes the finger joints instead.
"""

from __future__ import annotations

from dataclasses import dataclass

import mink
import numpy as np

from hardware.geometry import Pose3D
from hardware.models.allegro_hand import TIP_SITES

from .kinematics import HAND_DADR, WRIST_NV, KinematicHand

SOLVER = "daqp"


@dataclass(frozen=True)
class TrajectoryIKConfig:
    """Wrist + finger IK recovery, eq. (7)-(8)."""

    first_iterations: int = 20
    iterations: int = 1
    """Gauss-Newton steps per frame, warm-started from the previous frame."""
    extra_iterations: int = 4
    """Further steps for a frame whose error is still above ``tol_m``."""
    w_wrist_pos: float = 0.3
    w_wrist_rot: float = 0.1
    """Costs of L_wrist (eq. 8): the wrist pulled towards the previous frame's wrist pose."""
    w_posture: float = 0.01
    """Pull of the finger joints towards the contact posture."""
    tol_m: float = 0.004
    """A trajectory whose fingertips miss their plan by more than this (m) at any frame is dropped."""
    damping: float = 1e-3


@dataclass
class ContactIKResult:
    qpos: np.ndarray
    """(23,) wrist pose and A_hand."""
    tip_error_m: np.ndarray
    """(4,) distance of each fingertip from its target (0 for free fingers)."""
    align_cos: np.ndarray
    """(4,) cos of the angle between d_TIP and d_hat (1 for free fingers)."""


class HandIK:
    """mink tasks on one kinematic hand; build once per worker and reuse (not thread-safe)."""

    def __init__(self) -> None:
        self.hand = KinematicHand.build()
        m = self.hand.model
        self.model = m
        self.config = mink.Configuration(m)
        self.tip_tasks = [mink.FrameTask(s, "site", position_cost=1.0, orientation_cost=0.0) for s in TIP_SITES]
        self.align_tasks = [mink.AxisAlignTask(s, "site", axis=(0.0, 0.0, 1.0), cost=1.0) for s in TIP_SITES]
        self.wrist_task = mink.FrameTask("hand_root", "body", position_cost=1.0, orientation_cost=1.0)
        self.posture = mink.PostureTask(m, cost=1e-2)
        self.limits = [mink.ConfigurationLimit(m)]
        self.freeze_wrist = mink.DofFreezingTask(m, dof_indices=list(range(WRIST_NV)))
        self.freeze_fingers = mink.DofFreezingTask(m, dof_indices=list(range(HAND_DADR.start, HAND_DADR.stop)))

    def _step(self, tasks, constraints, damping: float) -> None:
        v = mink.solve_ik(self.config, tasks, 1.0, SOLVER, damping=damping, limits=self.limits,
                          constraints=constraints)
        self.config.integrate_inplace(v, 1.0)

    # ------------------------------------------------------------------ eq. (1)-(2)
    def solve_contact(self, wrist: Pose3D, a_init: np.ndarray, tip_targets: np.ndarray, d_hat: np.ndarray,
                      contact: np.ndarray, w_pinch: float, iterations: int) -> ContactIKResult:
        """Finger joints for a fixed wrist: contact fingers (``contact`` (4,) bool) reach ``tip_targets``
        (4, 3) m with d_TIP along ``d_hat`` (4, 3), the alignment weighted by ``w_pinch``, in ``iterations``
        Gauss-Newton steps; free fingers stay at ``a_init``."""
        q0 = self.hand.qpos_of(wrist, a_init)
        self.config.update(q0)
        self.posture.set_target(q0)
        cost = np.zeros(self.model.nv)
        cost[HAND_DADR] = 1e-3
        for f in range(4):
            if not contact[f]:
                cost[HAND_DADR.start + 4 * f:HAND_DADR.start + 4 * f + 4] = 1.0  # free finger: keep it
        self.posture.set_cost(cost)
        tasks = [self.posture]
        for f in np.flatnonzero(contact):
            self.tip_tasks[f].set_target(mink.SE3.from_translation(tip_targets[f]))
            self.align_tasks[f].set_cost(w_pinch)
            self.align_tasks[f].set_target(d_hat[f] / np.linalg.norm(d_hat[f]))
            tasks += [self.tip_tasks[f], self.align_tasks[f]]
        for _ in range(iterations):
            self._step(tasks, [self.freeze_wrist], 1e-4)
        q = self.config.q.copy()
        tips = self.hand.tips(q)
        dirs = self.hand.tip_directions()
        err = np.where(contact, np.linalg.norm(tips - tip_targets, axis=1), 0.0)
        dh = d_hat / np.linalg.norm(d_hat, axis=1, keepdims=True)
        cos = np.where(contact, np.einsum("ij,ij->i", dirs, dh), 1.0)
        return ContactIKResult(q, err, cos)

    # ------------------------------------------------------------------ eq. (7)-(8)
    def solve_trajectory(self, q_contact: np.ndarray, tip_plan: np.ndarray, cfg: TrajectoryIKConfig,
                         wrist_only: bool = False, posture_qpos: np.ndarray | None = None,
                         posture_cost: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """qpos (T, 23) tracking the fingertip plan ``tip_plan`` (T, 4, 3) from the contact pose, and the
        per-frame worst fingertip error (T,) m. The posture task pulls the finger joints towards
        ``posture_qpos`` (23,) (default ``q_contact``) with ``posture_cost`` (16,) per joint (default
        ``cfg.w_posture`` for every joint)."""
        T = tip_plan.shape[0]
        out = np.empty((T, self.model.nq))
        err = np.empty(T)
        self.config.update(q_contact)
        self.posture.set_target(q_contact if posture_qpos is None else posture_qpos)
        cost = np.zeros(self.model.nv)
        cost[HAND_DADR] = cfg.w_posture if posture_cost is None else posture_cost
        self.posture.set_cost(cost)
        self.wrist_task.set_position_cost(cfg.w_wrist_pos)
        self.wrist_task.set_orientation_cost(cfg.w_wrist_rot)
        constraints = [self.freeze_fingers] if wrist_only else None
        tasks = [*self.tip_tasks, self.wrist_task, self.posture]
        for t in range(T):
            self.wrist_task.set_target(self.config.get_transform_frame_to_world("hand_root", "body"))
            for f in range(4):
                self.tip_tasks[f].set_target(mink.SE3.from_translation(tip_plan[t, f]))
            n_it = cfg.first_iterations if t == 0 else cfg.iterations
            for _ in range(n_it):
                self._step(tasks, constraints, cfg.damping)
            e = float(np.max(np.linalg.norm(self.hand.tips(self.config.q) - tip_plan[t], axis=1)))
            k = 0
            while e > 0.5 * cfg.tol_m and k < cfg.extra_iterations:
                self._step(tasks, constraints, cfg.damping)
                e = float(np.max(np.linalg.norm(self.hand.tips(self.config.q) - tip_plan[t], axis=1)))
                k += 1
            out[t] = self.config.q
            err[t] = e
        return out, err

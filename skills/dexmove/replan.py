"""A model-based motion planner for the push phase: the synthesis planner (paper eq. 3-8) re-run on the
measured state every chunk.

Synthesis (Sec. 3.1.2) plans a whole episode open-loop from the contact: the object's path eased to the
target, the fingertips rigidly attached to it (eq. 3, no slip), pressed along their contact normals by
the planned indentation (eq. 5), and the hand recovered by IK (eq. 7-8). :class:`ReplanPolicy` applies
the same three steps to the *next chunk only*, from what the sensors say now:

* **object motion** - from the tracked pose towards the target at a bounded speed: a time-to-go
  ``tau = max(|dp| / v, |dyaw| * lever / v_rot, |dyaw| / w, tau_min)`` and per frame ``k`` the fraction
  ``min(1, k dt / tau)`` of the remaining displacement (so it slows down exponentially near the goal),
  ``min(1, yaw_gain k dt / tau)`` of the remaining turn (the turn leads: yaw lags most);
* **fingertips (eq. 3, 5)** - the measured fingertip positions (forward kinematics of the measured hand),
  moved back onto the object's surface along the measured contact normal (tactile contact point to
  fingertip centre), carried rigidly with the object's planned motion, then pressed in by the force
  planner's ``G_{1:T_f}`` (TaFo-Net's plan, as eq. 5's ``g``);
* **hand (eq. 7-8)** - :meth:`~dexmove.hand_model.ik.HandIK.solve_trajectory`, warm-started from
  the current *command*.

It serves as a planner baseline (``--method replan``: the DexMove pipeline without the learned motion
policy) and as the expert whose closed-loop rollouts give DexMove-Policy training data that covers the
states closed-loop control visits (``dexmove record rollouts``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dexmove.hand_model.ik import HandIK, TrajectoryIKConfig
from hardware import allegro
from hardware.control import CONTROL_PERIOD_S
from hardware.geometry import mat_to_quat, mat_to_rot6d, quat_to_mat, rot6d_to_mat, rot_z, wrap_angle

from .planners import HandPlan

R_TIP = allegro.FINGERTIP_RADIUS_M


@dataclass(frozen=True)
class ReplanConfig:
    """Speeds of the planned object motion and the chunk length (SI units)."""

    horizon: int = 5
    """Frames planned per chunk (T_f)."""
    speed_m_s: float = 0.08
    """Object translation speed while farther than ``speed_m_s * tau_min_s`` from the goal (m/s)."""
    rotation_speed_m_s: float = 0.05
    """Speed of a point ``lever_m`` from the object centre due to the turn (m/s)."""
    yaw_rate_rad_s: float = 0.6
    """Bounds the time-to-go by the turn; the planned yaw rate peaks at ``yaw_gain`` times this."""
    lever_m: float = 0.1
    yaw_gain: float = 3.0
    """The planned turn runs this many times faster than the time-to-go (capped at the remaining turn):
    the object's yaw lags the fingers more than its position does (the contacts slip tangentially), and
    leading it makes up for that (``docs/evaluation.md``)."""
    tau_min_s: float = 0.5
    """Smallest time-to-go: the approach to the goal is exponential with this time constant (s)."""
    depth_range_m: tuple[float, float] = (0.0005, 0.004)
    """The planned indentation G is clipped to this range for fingers in contact (m)."""
    default_depth_m: float = 0.0015
    """Indentation used when no force plan is given (m)."""
    ik_iterations: int = 2
    """IK Gauss-Newton steps per planned frame."""
    reach_m: float = 0.03
    """A finger not in contact whose fingertip is this close to the object's surface closes in on it."""
    approach_step_m: float = 0.004
    """How far such a finger moves towards the surface per chunk (m)."""
    wrist_only: bool = False
    """Appx. A.5.3's ablation: the finger joints stay at the contact posture, only the wrist moves."""
    hold_tip_height: bool = True
    """Plan the fingertips at the height they had at the first chunk after contact (no sinking or creeping
    up the object through repeated re-planning from measured tips)."""
    markov: bool = False
    """Plan from the current state alone (the DAgger labeller, ``skills.dexmove.dagger``): fingertip heights and
    the IK's posture reference are the current ones instead of those latched at the first chunk. The
    latches are state a learned policy cannot see: a latched expert labelling the policy's states asks for
    6-9 mm height jumps and, through the posture reference, joint jumps of 0.13 rad median (1.6 rad at
    worst) that no history explains."""
    abduction_cost: float = 1.0
    """IK posture cost holding the fingers' side-to-side joints (``*_j0``) and the thumb's rotation at
    the contact posture: adjacent fingers squeezed sideways collide."""
    posture_cost: float = 0.01
    """IK posture cost of the other finger joints."""


class ReplanPolicy:
    """A :class:`~skills.dexmove.planners.MotionPolicy` re-planning eq. (3)-(8) from the measured state each chunk."""

    def __init__(self, config: ReplanConfig | None = None):
        self.config = config or ReplanConfig()
        self._local_cloud: np.ndarray | None = None
        self._posture: np.ndarray | None = None
        self._tip_z: np.ndarray | None = None
        cost = np.full(16, self.config.posture_cost)
        cost[[j for finger in allegro.ABDUCTION_JOINTS for j in finger]] = self.config.abduction_cost
        self._posture_cost = cost
        self.ik = HandIK()
        self.ik_cfg = TrajectoryIKConfig(first_iterations=6, iterations=self.config.ik_iterations,
                                         extra_iterations=2)

    def set_object(self, cloud_m: np.ndarray, obj_pose: np.ndarray) -> None:
        """Remember the object's surface points (N, 3), table frame, seen at ``obj_pose`` (x, y, yaw)."""
        cloud = np.asarray(cloud_m, float)
        x, y, yaw = (float(v) for v in obj_pose[:3])
        self._posture = self._tip_z = None  # latched at the first chunk after contact
        self._local_cloud = np.column_stack([(cloud[:, :2] - [x, y]) @ rot_z(-yaw)[:2, :2].T, cloud[:, 2]])

    def _surface_now(self, obj: np.ndarray) -> np.ndarray | None:
        if self._local_cloud is None:
            return None
        R = rot_z(float(obj[2]))[:2, :2]
        return np.column_stack([self._local_cloud[:, :2] @ R.T + obj[:2], self._local_cloud[:, 2]])

    def object_motion(self, obj_pose: np.ndarray, target: np.ndarray) -> np.ndarray:
        """(H, 3) planned displacement (dx, dy, dyaw) of the object at frames 1..H from ``obj_pose`` (3,)."""
        c = self.config
        dp = np.asarray(target[:2], float) - np.asarray(obj_pose[:2], float)
        dyaw = wrap_angle(float(target[2]) - float(obj_pose[2]))
        dist = float(np.linalg.norm(dp))
        tau = max(dist / c.speed_m_s, abs(dyaw) * c.lever_m / c.rotation_speed_m_s, abs(dyaw) / c.yaw_rate_rad_s,
                  c.tau_min_s)
        k = np.arange(1, c.horizon + 1)
        s = np.minimum(1.0, k * CONTROL_PERIOD_S / tau)
        s_yaw = np.minimum(1.0, c.yaw_gain * k * CONTROL_PERIOD_S / tau)
        return np.column_stack([s * dp[0], s * dp[1], s_yaw * dyaw])

    def predict(self, history: dict[str, np.ndarray], target: np.ndarray, forces: np.ndarray | None,
                seed: int = 0) -> HandPlan:
        c = self.config
        hand = self.ik.hand
        obj = np.asarray(history["obj_pose"], float)[-1]
        q_meas = _qpos(history, "")
        q_cmd = _qpos(history, "_plan") if "a_hand_plan" in history else q_meas
        tips = hand.tips(q_meas)
        in_contact = np.asarray(history["in_contact"], bool)[-1]
        contact_pt = np.asarray(history["contact_pos"], float)[-1]
        depth_now = np.asarray(history["force"], float)[-1]
        normals_out = np.zeros((4, 3))
        for f in np.flatnonzero(in_contact):
            n = tips[f] - contact_pt[f]
            n[2] = 0.0  # push in the table plane
            norm = float(np.linalg.norm(n))
            if norm > 1e-6:
                normals_out[f] = n / norm
        surface = tips + normals_out * depth_now[:, None]  # tips moved back to zero indentation
        approach = np.zeros((4, 3))
        cloud = self._surface_now(obj)
        if cloud is not None and not c.wrist_only:  # fingers near the object but not touching it close in
            for f in np.flatnonzero(~in_contact):
                d = cloud - tips[f]
                d[:, 2] = 0.0
                dist = np.linalg.norm(d, axis=1)
                j = int(np.argmin(dist))
                gap = float(dist[j]) - R_TIP
                if 0.0 < gap < c.reach_m and dist[j] > 1e-6:
                    approach[f] = d[j] / dist[j] * min(gap + c.default_depth_m, c.approach_step_m)
        surface = surface + approach
        motion = self.object_motion(obj, target)
        if forces is None or np.asarray(forces).size == 0:
            g = np.full((c.horizon, 4), c.default_depth_m)
        else:
            g = np.asarray(forces, float).reshape(-1, 4)
            g = np.concatenate([g, np.repeat(g[-1:], max(0, c.horizon - len(g)), axis=0)])[:c.horizon]
        g = np.clip(g, *c.depth_range_m) * in_contact[None]
        centre = np.array([obj[0], obj[1], 0.0])
        if self._tip_z is None or c.markov:
            self._tip_z = surface[:, 2].copy()
        if c.hold_tip_height:
            surface[:, 2] = self._tip_z
        plan = np.empty((c.horizon, 4, 3))
        for k, (dx, dy, dyaw) in enumerate(motion):
            R = rot_z(dyaw)
            plan[k] = (surface - centre) @ R.T + centre + np.array([dx, dy, 0.0])
            plan[k] -= (normals_out @ R.T) * g[k][:, None]
        if self._posture is None or c.markov:
            self._posture = q_cmd.copy()
        if c.wrist_only:
            q_cmd = q_cmd.copy()
            q_cmd[7:] = self._posture[7:]
        qpos, _err = self.ik.solve_trajectory(q_cmd, plan, self.ik_cfg, wrist_only=c.wrist_only,
                                              posture_qpos=self._posture, posture_cost=self._posture_cost)
        rot6 = np.stack([mat_to_rot6d(quat_to_mat(q[3:7] / np.linalg.norm(q[3:7]))) for q in qpos])
        return HandPlan(a_hand=qpos[:, 7:].copy(), wrist_pos=qpos[:, :3].copy(), wrist_rot6d=rot6)


def _qpos(history: dict[str, np.ndarray], suffix: str) -> np.ndarray:
    pos = np.asarray(history["wrist_pos" + suffix], float)[-1]
    R = rot6d_to_mat(np.asarray(history["wrist_rot6d" + suffix], float)[-1])
    a = np.asarray(history["a_hand" + suffix], float)[-1]
    return np.concatenate([pos, mat_to_quat(R), a])


__all__ = ["ReplanConfig", "ReplanPolicy"]

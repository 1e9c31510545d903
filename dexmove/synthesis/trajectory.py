"""Targets and force-conditioned trajectories (Sec. 3.1.2, eq. 3-8).

* **Target**: an admissible direction plus jitter, a distance in ``distance_range_m`` and a yaw change
  of up to ``max_yaw_rad`` whose sense follows the yaw drift the direction test observed (with
  probability ``yaw_follows_torque``), else random.
* **Object path**: position and yaw eased from the start to the target (minimum-jerk profile), at
  ``peak_speed_m_s`` / ``peak_yaw_rate_rad_s``, then ``settle_frames`` of hold. The episode is shifted on the
  table (physics is translation invariant on the uniform table) so start and target fit.
* **Eq. (3)** no slip: ``P_t^TIP = P_t^obj + R_z(w_t - w_0) (P_0^TIP - P_0^obj)``.
* **Eq. (5)** force augmentation: each contact finger pressed into the object along its contact normal
  n (rotating with the object): ``P_hat_t = P_t - n_t g_t`` with ``g_t`` ramping between two draws of
  ``base_depth_m + N(0, sigma)`` (clipped to ``depth_range_m``). A positive mean keeps the fingers
  pushing; the spread gives the force diversity of Fig. 2c.
* **Eq. (4)** force surrogate: ``G_t = r - distance(P_hat_t, surface)`` (>= 0), the planned indentation.
* **Eq. (7)-(8)**: :meth:`HandIK.solve_trajectory`. A trajectory whose wrist leaves the arm's
  workspace, outruns the arm's speed limits or whose IK misses the fingertip plan is discarded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hardware import allegro
from hardware.control import CONTROL_PERIOD_S
from hardware.geometry import Pose2D, Pose3D, mat_to_rot6d, quat_to_mat, rot_z
from hardware.interfaces.arm import ArmLimits, WorkspaceBounds

from ..hand_model.ik import HandIK, TrajectoryIKConfig
from .config import TargetConfig
from .contact import Contact, _to_object
from .directions import Direction
from .instances import TABLE_SIZE_M, ObjectInstance

R_TIP = allegro.FINGERTIP_RADIUS_M


@dataclass
class Target:
    direction: float
    """Heading of the translation (rad)."""
    distance_m: float
    yaw_change_rad: float
    offset: np.ndarray
    """(2,) planar shift of the whole episode on the table (m)."""

    def start(self, inst: ObjectInstance) -> Pose2D:
        return Pose2D(float(self.offset[0]), float(self.offset[1]), inst.yaw_rad)

    def goal(self, inst: ObjectInstance) -> Pose2D:
        u = np.array([math.cos(self.direction), math.sin(self.direction)])
        p = self.offset + self.distance_m * u
        return Pose2D(float(p[0]), float(p[1]), inst.yaw_rad + self.yaw_change_rad)


@dataclass
class Plan:
    """One planned episode, already shifted by the target offset (table frame)."""

    obj_path: np.ndarray
    """(T, 3) x, y, yaw (unwrapped)."""
    tips: np.ndarray
    """(T, 4, 3) P_hat_TIP after augmentation."""
    force: np.ndarray
    """(T, 4) planned G (m)."""
    qpos: np.ndarray
    """(T, 23) wrist pose + A_hand from the IK."""
    ik_error_m: float

    @property
    def num_frames(self) -> int:
        return self.obj_path.shape[0]

    def wrist_pos(self) -> np.ndarray:
        return self.qpos[:, :3]

    def wrist_quat(self) -> np.ndarray:
        return self.qpos[:, 3:7]

    def wrist_rot6d(self) -> np.ndarray:
        return np.stack([mat_to_rot6d(quat_to_mat(q)) for q in self.wrist_quat()])

    def a_hand(self) -> np.ndarray:
        return self.qpos[:, 7:]

    def wrist_pose(self, t: int) -> Pose3D:
        return Pose3D(self.qpos[t, :3], self.qpos[t, 3:7])


def _footprint_radius(inst: ObjectInstance) -> float:
    return float(np.max(np.linalg.norm(inst.obj.local_footprint(), axis=1)))


def sample_target(rng: np.random.Generator, inst: ObjectInstance, directions: list[Direction],
                  cfg: TargetConfig) -> Target | None:
    """A target consistent with the admissible ``directions``; None when no shift fits it on the table."""
    d = directions[int(rng.integers(len(directions)))]
    angle = d.angle + float(rng.uniform(-cfg.direction_jitter_rad, cfg.direction_jitter_rad))
    dist = float(rng.uniform(*cfg.distance_range_m))
    mag = float(rng.uniform(0.0, cfg.max_yaw_rad))
    if abs(d.yaw_rate) > 1e-3 and rng.random() < cfg.yaw_follows_torque:
        sign = math.copysign(1.0, d.yaw_rate)
    else:
        sign = 1.0 if rng.random() < 0.5 else -1.0
    if rng.random() < cfg.yaw_from_drift:
        drift = d.yaw_rate * dist * float(rng.uniform(0.8, 1.2))
        mag, sign = min(abs(drift), cfg.max_yaw_rad), math.copysign(1.0, drift)
    u = np.array([math.cos(angle), math.sin(angle)])
    room = np.asarray(TABLE_SIZE_M) / 2 - _footprint_radius(inst) - cfg.table_margin_m
    mid = -dist * u / 2
    for _ in range(10):
        off = mid + rng.uniform(-1, 1, 2) * np.maximum(room - np.abs(dist * u / 2), 0.0)
        if np.all(np.abs(off) <= room) and np.all(np.abs(off + dist * u) <= room):
            return Target(angle, dist, sign * mag, off)
    return None


def min_jerk(n: int) -> np.ndarray:
    """(n,) minimum-jerk progress from 0 to 1."""
    s = np.linspace(0.0, 1.0, n)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


MIN_JERK_PEAK = 1.875
"""Peak / mean speed of the minimum-jerk profile."""


def object_path(inst: ObjectInstance, target: Target, cfg: TargetConfig, lever_m: float = 0.2) -> np.ndarray:
    """(T, 3) eased path (x, y, yaw) in the table frame, object at the origin (offset not applied).

    The duration keeps a point ``lever_m`` from the object centre (the wrist) under ``peak_speed_m_s``
    for the translation plus ``peak_rotation_speed_m_s`` for the turn about the centre, and the yaw
    rate under ``peak_yaw_rate_rad_s``."""
    travel_s = target.distance_m / cfg.peak_speed_m_s + abs(target.yaw_change_rad) * lever_m / cfg.peak_rotation_speed_m_s
    move_s = MIN_JERK_PEAK * max(travel_s, abs(target.yaw_change_rad) / cfg.peak_yaw_rate_rad_s)
    move_s = max(move_s, 0.5)
    n = int(math.ceil(move_s / CONTROL_PERIOD_S)) + 1
    s = np.concatenate([min_jerk(n), np.ones(cfg.settle_frames)])
    u = np.array([math.cos(target.direction), math.sin(target.direction)])
    xy = s[:, None] * (target.distance_m * u)[None]
    yaw = inst.yaw_rad + s * target.yaw_change_rad
    return np.column_stack([xy, yaw])


def rigid_tips(path: np.ndarray, tips0: np.ndarray, obj0_xy: np.ndarray, yaw0: float) -> np.ndarray:
    """Eq. (3): (T, 4, 3) fingertips rigidly attached to the object along ``path`` (T, 3)."""
    rel = tips0.copy()
    rel[:, :2] -= obj0_xy
    out = np.empty((path.shape[0], *tips0.shape))
    for t, (x, y, yaw) in enumerate(path):
        out[t] = rel @ rot_z(yaw - yaw0).T + np.array([x, y, 0.0])
    return out


def rotate_normals(path: np.ndarray, normals0: np.ndarray, yaw0: float) -> np.ndarray:
    """(T, 4, 3): contact normals n turning with the object."""
    return np.stack([normals0 @ rot_z(yaw - yaw0).T for yaw in path[:, 2]])


def draw_depths(rng: np.random.Generator, touching: np.ndarray, T: int, cfg: TargetConfig) -> np.ndarray:
    """(T, 4) planned indentation g of eq. (5): a ramp between two draws per contact finger, 0 elsewhere."""
    a = np.clip(cfg.base_depth_m + rng.normal(0.0, cfg.force_sigma_m, 4), *cfg.depth_range_m)
    b = np.clip(cfg.base_depth_m + rng.normal(0.0, cfg.force_sigma_m, 4), *cfg.depth_range_m)
    s = np.linspace(0.0, 1.0, T)[:, None]
    return ((1 - s) * a + s * b) * touching[None]


def augment(tips: np.ndarray, normals: np.ndarray, depth_m: np.ndarray) -> np.ndarray:
    """Eq. (5): fingertips (T, 4, 3) displaced by ``-n g`` (into the object) for depths (T, 4) m."""
    return tips - normals * depth_m[..., None]


def force_surrogate(inst: ObjectInstance, path: np.ndarray, tips: np.ndarray) -> np.ndarray:
    """Eq. (4): G = max(0, r - distance(P_TIP, surface)) (T, 4) m for tips (T, 4, 3) along ``path``
    (object at the origin pose shifted by ``path``)."""
    T = tips.shape[0]
    local = np.empty_like(tips)
    for t, (x, y, yaw) in enumerate(path):
        p = tips[t] - np.array([x, y, 0.0])
        p = p @ rot_z(yaw - inst.yaw_rad)  # undo the path's rotation about the object centre
        local[t] = p
    dist = inst.geometry.distance(_to_object(inst, local.reshape(-1, 3))).reshape(T, 4)
    return np.maximum(0.0, R_TIP - dist)


ARM_REACH_STRIDE = 5
"""With ``SynthConfig.arm_reach``, every this-many-th frame of a plan's wrist path is checked (and the last)."""


def arm_can_follow(qpos: np.ndarray, reach) -> bool:
    """Can the arm behind ``reach`` (a :class:`hardware.arm_reach.ArmReach`) hold the wrist path of ``qpos``
    (T, 7 + 16: wrist position, quaternion, fingers)? Checked every :data:`ARM_REACH_STRIDE` frames,
    warm-started along the path from the rest posture."""
    frames = list(range(0, len(qpos), ARM_REACH_STRIDE))
    if frames[-1] != len(qpos) - 1:
        frames.append(len(qpos) - 1)
    reach.reset()
    for t in frames:
        chk = reach.check(Pose3D(qpos[t, :3].astype(float), qpos[t, 3:7].astype(float)))
        if not chk.reachable:
            return False
        reach.reset(chk.q_rad)
    return True


def within_limits(qpos: np.ndarray, workspace: WorkspaceBounds, limits: ArmLimits, slack: float = 0.9) -> bool:
    """The wrist trajectory stays in the workspace box and under ``slack`` x the arm's speed limits."""
    pos = qpos[:, :3]
    if not all(workspace.contains(p) for p in pos):
        return False
    if len(pos) < 2:
        return True
    v = np.linalg.norm(np.diff(pos, axis=0), axis=1) / CONTROL_PERIOD_S
    q = qpos[:, 3:7]
    dots = np.clip(np.abs(np.einsum("ij,ij->i", q[1:], q[:-1])), 0.0, 1.0)
    w = 2 * np.arccos(dots) / CONTROL_PERIOD_S
    return bool(v.max() <= slack * limits.max_linear_speed_m_s and w.max() <= slack * limits.max_angular_speed_rad_s)


def plan_episode(rng: np.random.Generator, inst: ObjectInstance, contact: Contact, target: Target,
                 ik: HandIK, tcfg: TargetConfig, icfg: TrajectoryIKConfig, wrist_only: bool) -> Plan:
    """Eq. (3)-(8) for one target and one force draw (unshifted IK, then shifted by the target offset)."""
    lever = float(np.linalg.norm(contact.wrist.position[:2])) + 0.05
    path = object_path(inst, target, tcfg, lever)
    tips = rigid_tips(path, contact.tips, np.zeros(2), inst.yaw_rad)
    normals = rotate_normals(path, contact.normals, inst.yaw_rad)
    depth = draw_depths(rng, contact.touching, path.shape[0], tcfg)
    tips_hat = augment(tips, normals, depth)
    force = force_surrogate(inst, path, tips_hat)
    qpos, err = ik.solve_trajectory(contact.qpos, tips_hat, icfg, wrist_only=wrist_only)
    shift = np.array([*target.offset, 0.0])
    path = path + np.array([*target.offset, 0.0])
    tips_hat = tips_hat + shift
    qpos = qpos.copy()
    qpos[:, :3] += shift
    return Plan(path, tips_hat, force, qpos, float(err.max()))

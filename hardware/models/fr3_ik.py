"""Differential inverse kinematics of the FR3 carrying the hand, with mink (a QP per step, DAQP backend).

One :class:`Fr3Ik` serves both sides of the arm:

* the **simulated arm** (:mod:`hardware.sim.arm_servo`) calls :meth:`Fr3Ik.step` once per servo tick to turn
  the speed-limited Cartesian wrist command into joint targets, as the real robot's controller does;
* the **reachability check** (:class:`~hardware.arm_reach.ArmReach`, used by the safety layer on every
  rig, real or simulated) calls :meth:`Fr3Ik.solve` to find the nearest pose the arm can hold.

The problem runs on an arm-only kinematic model (no hand joints, no objects): the FR3 of
:mod:`hardware.models.fr3` placed at its base pose in the table frame, the hand mount on the flange with
the site ``wrist`` at DexMove's wrist frame (``hand_root``: +z along the fingers), and the table top as a
box. Tasks and limits per step:

* a ``FrameTask`` on ``wrist`` towards the target (position cost 1 per m, orientation cost
  ``orientation_cost`` per rad);
* a weak ``PostureTask`` towards the rest posture (keeps the elbow up and away from singularities,
  and fixes the arm's one redundant degree of freedom);
* joint limits with ``joint_margin_rad`` of margin, joint-velocity limits (``velocity_fraction`` of the
  FR3's) in :meth:`step`, and collision avoidance between the arm's links and the table top
  (``table_clearance_m``).

Angles are radians, lengths metres, poses in the table frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import lru_cache

import mink
import mujoco
import numpy as np

from ..geometry import Pose3D
from .fr3 import Fr3Config, build_fr3
from .fr3_kinematics import HOME_RAD, JOINT_LOWER_RAD, JOINT_UPPER_RAD, N_JOINTS, VELOCITY_LIMIT_RAD_S

__all__ = ["READY_SEED_RAD", "Fr3Ik", "Fr3IkConfig", "Fr3IkSolution", "Fr3Mount", "WRIST_SITE", "rest_posture"]

SOLVER = "daqp"
READY_SEED_RAD = (0.0, -0.5, 0.0, -2.8, 0.0, 2.3, math.pi / 4)
"""Where :func:`rest_posture` starts: the arm facing the table (joints 1, 3, 5 at zero), elbow up and
folded, the flange pointing down - the family of postures the FR3 works in over a table."""
WRIST_SITE = "wrist"
SELF_DETECTION_M = 0.1
"""Link pairs farther apart than the self clearance plus this (m) do not enter an IK step's constraints."""
SELF_CHECK_DISTMAX_M = 1e-3
""":meth:`Fr3Ik._self_distance` needs only the sign: farther pairs are cut off here (cheaper)."""
TABLE_GEOM = "table"


@dataclass(frozen=True)
class Fr3Mount:
    """The adapter plate between the flange and the hand: DexMove's wrist frame in the flange frame."""

    length_m: float = 0.02
    """Plate thickness along the flange's z axis (m); the reference gives "tens of millimetres"."""
    yaw_rad: float = math.pi / 4
    """Rotation of the hand about the flange's z axis (rad); pi/4 makes the FR3's home posture hold the
    hand fingers-down with its palmar side (+x) facing away from the robot."""
    radius_m: float = 0.04
    """Collision radius of the plate (m)."""

    def wrist_in_flange(self) -> Pose3D:
        """T_flange_wrist."""
        h = self.yaw_rad / 2
        return Pose3D(np.array([0.0, 0.0, self.length_m]), np.array([math.cos(h), 0.0, 0.0, math.sin(h)]))


@dataclass(frozen=True)
class Fr3IkConfig:
    """Costs, limits and iteration counts of the arm's IK (radians, metres)."""

    orientation_cost: float = 0.3
    """Cost per radian of wrist orientation error, against 1 per metre of position error."""
    posture_cost: float = 1e-3
    rest_rad: tuple[float, ...] = HOME_RAD
    """Posture the redundancy is pulled towards (the FR3 home posture)."""
    joint_margin_rad: float = 0.03
    """Joint targets stay this far inside the joint ranges."""
    velocity_fraction: float = 0.9
    """Joint speeds in :meth:`Fr3Ik.step` are limited to this fraction of the FR3's limits."""
    table_clearance_m: float = 0.02
    """Arm links (not the hand) keep this far above the table top."""
    self_clearance_m: float = 0.01
    """Every two arm links that are not neighbours keep this far apart: folded far enough, the flange
    meets the forearm (or the forearm's strut the shoulder), and the servo then pushes a joint against it
    at its torque limit while the wrist stays short of its target."""
    damping: float = 1e-2
    """Levenberg-Marquardt damping of the servo steps (:meth:`Fr3Ik.step`): keeps joint speeds bounded near
    the shoulder and wrist singularities (with 1e-4 joint 1 and 3 swung against each other at the velocity
    limit while the wrist barely moved)."""
    solve_damping: float = 1e-4
    """Damping of :meth:`Fr3Ik.solve` (static: accuracy matters, speed does not)."""
    solve_iterations: int = 40
    """Gauss-Newton steps of :meth:`Fr3Ik.solve` at most."""
    tol_m: float = 1e-4
    tol_rad: float = 1e-3
    """:meth:`Fr3Ik.solve` stops once the error is below both."""
    table_size_m: tuple[float, float] = (1.0, 0.8)
    """Table top extents (x, y) centred on the table frame's origin, its surface at z = 0 (m)."""
    table_thickness_m: float = 0.04
    arm: Fr3Config = field(default_factory=Fr3Config)
    """The arm (its base pose in the table frame)."""
    mount: Fr3Mount = field(default_factory=Fr3Mount)
    wrist_in_flange: tuple[float, ...] | None = None
    """A calibrated T_flange_wrist as (x, y, z m, qw, qx, qy, qz), instead of ``mount``'s plate."""

    @classmethod
    def for_rig(cls, base_in_table: Pose3D, wrist_in_flange: Pose3D, **kw) -> Fr3IkConfig:
        """The IK of a calibrated rig: T_table_base and T_flange_wrist (the real driver's frames)."""
        R = base_in_table.rotation
        rpy = (math.atan2(R[2, 1], R[2, 2]), -math.asin(max(-1.0, min(1.0, R[2, 0]))), math.atan2(R[1, 0], R[0, 0]))
        arm = Fr3Config(base_position_m=tuple(float(v) for v in base_in_table.position), base_rpy_rad=rpy)
        return cls(arm=arm, wrist_in_flange=tuple(float(v) for v in (*wrist_in_flange.position, *wrist_in_flange.quat)),
                   **kw)

    def mount_pose(self) -> Pose3D:
        """T_flange_wrist."""
        if self.wrist_in_flange is None:
            return self.mount.wrist_in_flange()
        v = np.asarray(self.wrist_in_flange, float)
        return Pose3D(v[:3], v[3:])


@dataclass(frozen=True)
class Fr3IkSolution:
    """Joint angles and how close their wrist pose comes to the target."""

    q_rad: np.ndarray
    """(7,) joint angles."""
    wrist: Pose3D
    """The wrist pose ``q_rad`` holds (table frame)."""
    position_error_m: float
    rotation_error_rad: float
    iterations: int


class Fr3Ik:
    """mink on the arm-only model; build once per rig and reuse (not thread-safe)."""

    def __init__(self, config: Fr3IkConfig | None = None):
        self.config = cfg = config or Fr3IkConfig()
        build = build_fr3(None, replace(cfg.arm, visual_geoms=False, self_collision=True))
        spec = build.spec
        mount = cfg.mount_pose()
        plate = build.flange.add_body(name="mount", pos=list(mount.position), quat=list(mount.quat))
        plate.add_site(name=WRIST_SITE, size=[0.005, 0, 0])
        sx, sy = cfg.table_size_m
        spec.worldbody.add_geom(name=TABLE_GEOM, type=mujoco.mjtGeom.mjGEOM_BOX,
                                pos=[0, 0, -cfg.table_thickness_m / 2],
                                size=[sx / 2, sy / 2, cfg.table_thickness_m / 2])
        self.model = spec.compile()
        self.joint_names = build.joint_names
        m = self.model
        self._site = m.site(WRIST_SITE).id
        self.configuration = mink.Configuration(m)
        self.frame_task = mink.FrameTask(WRIST_SITE, "site", position_cost=1.0, orientation_cost=cfg.orientation_cost)
        self.posture_task = mink.PostureTask(m, cost=cfg.posture_cost)
        self.rest_rad = np.asarray(cfg.rest_rad, float)
        self.posture_task.set_target(self.rest_rad)
        arm_geoms = [g for g in range(m.ngeom)
                     if m.geom_bodyid[g] != 0 and m.body(int(m.geom_bodyid[g])).name not in (build.base.name,)]
        links = [g for g in range(m.ngeom) if m.geom_bodyid[g] != 0]  # mink drops same-body and neighbour pairs
        self.limits_static = [
            mink.ConfigurationLimit(m, min_distance_from_limits=cfg.joint_margin_rad),
            mink.CollisionAvoidanceLimit(m, [(arm_geoms, [TABLE_GEOM])],
                                         minimum_distance_from_collisions=cfg.table_clearance_m,
                                         collision_detection_distance=cfg.table_clearance_m + 0.1),
            mink.CollisionAvoidanceLimit(m, [(links, links)], minimum_distance_from_collisions=cfg.self_clearance_m,
                                         collision_detection_distance=cfg.self_clearance_m + SELF_DETECTION_M),
        ]
        self._self_pairs = list(self.limits_static[-1].geom_id_pairs)
        vmax = cfg.velocity_fraction * VELOCITY_LIMIT_RAD_S
        self.limits_moving = [*self.limits_static,
                              mink.VelocityLimit(m, {n: float(v) for n, v in zip(self.joint_names, vmax, strict=True)})]
        self.lower_rad = JOINT_LOWER_RAD + cfg.joint_margin_rad
        self.upper_rad = JOINT_UPPER_RAD - cfg.joint_margin_rad

    # ------------------------------------------------------------------ kinematics
    def forward(self, q_rad: np.ndarray) -> Pose3D:
        """The wrist pose (table frame) at joint angles ``q_rad`` (7,)."""
        self.configuration.update(np.asarray(q_rad, float))
        return self._wrist()

    def _wrist(self) -> Pose3D:
        d = self.configuration.data
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, d.site_xmat[self._site])
        return Pose3D(d.site_xpos[self._site].copy(), quat)

    def _set_target(self, target: Pose3D) -> None:
        self.frame_task.set_target(mink.SE3.from_rotation_and_translation(
            mink.SO3(np.asarray(target.quat, float)), np.asarray(target.position, float)))

    def _self_distance(self) -> float:
        """The smallest distance (m) between two arm links that are not neighbours, now, capped at
        :data:`SELF_CHECK_DISTMAX_M` (negative: they overlap)."""
        m, d = self.model, self.configuration.data
        return min(mujoco.mj_geomDistance(m, d, a, b, SELF_CHECK_DISTMAX_M, None) for a, b in self._self_pairs)

    def _errors(self, target: Pose3D) -> tuple[Pose3D, float, float]:
        w = self._wrist()
        return w, float(np.linalg.norm(w.position - target.position)), float(w.rotation_angle_to(target))

    # ------------------------------------------------------------------ solvers
    def step(self, q_rad: np.ndarray, target: Pose3D, dt_s: float) -> np.ndarray:
        """Joint angles (7,) after one velocity- and joint-limited step of ``dt_s`` from ``q_rad`` towards
        the wrist ``target``."""
        cfg = self.config
        q = np.asarray(q_rad, float)
        self.configuration.update(q)
        self._set_target(target)
        try:
            v = mink.solve_ik(self.configuration, [self.frame_task, self.posture_task], dt_s, SOLVER,
                              damping=cfg.damping, limits=self.limits_moving)
        except mink.NoSolutionFound:  # the limits cannot all hold from here (e.g. a link pushed below the
            return q.copy()           # clearance by a contact): hold this step rather than break them
        return np.clip(self.configuration.integrate(v, dt_s), JOINT_LOWER_RAD, JOINT_UPPER_RAD)

    def solve(self, target: Pose3D, q0_rad: np.ndarray | None = None, iterations: int | None = None) -> Fr3IkSolution:
        """Joint angles whose wrist comes nearest ``target`` within the joint limits and the table
        clearance, from ``q0_rad`` (default: the rest posture)."""
        cfg = self.config
        q = np.asarray(self.rest_rad if q0_rad is None else q0_rad, float).copy()
        self.configuration.update(q)
        self._set_target(target)
        n = cfg.solve_iterations if iterations is None else int(iterations)
        done = 0
        while done < n:
            try:
                v = mink.solve_ik(self.configuration, [self.frame_task, self.posture_task], 1.0, SOLVER,
                                  damping=cfg.solve_damping, limits=self.limits_static)
            except mink.NoSolutionFound:  # no step keeps every limit from here: the answer is where it got
                break
            before = self.configuration.q.copy()
            self.configuration.integrate_inplace(v, 1.0)
            if self._self_distance() < 0.0:  # a full step can jump past the linearised self-clearance limit
                self.configuration.update(before)
                break
            done += 1
            _, dp, dr = self._errors(target)
            if dp < cfg.tol_m and dr < cfg.tol_rad:
                break
        q = np.clip(self.configuration.q[:N_JOINTS].copy(), JOINT_LOWER_RAD, JOINT_UPPER_RAD)
        wrist, dp, dr = self._errors(target)
        return Fr3IkSolution(q, wrist, dp, dr, done)


@lru_cache(maxsize=16)
def _rest_posture(config: Fr3IkConfig, position: tuple[float, ...], quat: tuple[float, ...]) -> Fr3IkSolution:
    wrist = Pose3D(np.array(position), np.array(quat))
    first = Fr3Ik(replace(config, rest_rad=READY_SEED_RAD, posture_cost=1e-2)).solve(wrist, np.array(READY_SEED_RAD), 300)
    return Fr3Ik(replace(config, rest_rad=tuple(first.q_rad.tolist()))).solve(wrist, first.q_rad, 300)


def rest_posture(config: Fr3IkConfig, wrist: Pose3D) -> Fr3IkSolution:
    """The arm's rest posture for a home ``wrist`` pose: the IK solution nearest :data:`READY_SEED_RAD`
    (a strong pull towards it first, then the exact pose). Its ``position_error_m`` says whether the arm can
    hold that pose at all. Cached per (config, pose)."""
    return _rest_posture(config, tuple(float(v) for v in wrist.position), tuple(float(v) for v in wrist.quat))

"""The simulated world at run time: MuJoCo model + data, the Cartesian wrist servo, contact queries.

:class:`SimWorld` is the one object every simulated device reads from and writes to; it owns time.
Everything is deterministic: the same scene, config and seed give the same trajectory.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from .. import allegro
from ..errors import ConfigError, RegistryError
from ..geometry import Pose2D, Pose3D, axis_angle_to_quat, quat_conj, quat_mul, quat_to_axis_angle
from ..interfaces.arm import ArmLimits
from ..models.allegro_hand import DIP_SITES, TIP_GEOMS, TIP_SITES
from ..models.fr3_kinematics import VELOCITY_LIMIT_RAD_S
from ..models.tree import body_descendants
from ..types import CameraIntrinsics
from .arm_servo import ArmServoState, Fr3Servo
from .builder import apply_com_offsets, build_world_spec
from .config import WorldConfig, object_body_name

if TYPE_CHECKING:
    from ..scene import Scene

MJ_TO_CV = np.diag([1.0, -1.0, -1.0])
"""MuJoCo's camera frame (x right, y up, looking along -z) to OpenCV's optical frame (x right, y down, +z)."""


@dataclass(frozen=True)
class ContactInfo:
    """One active contact. ``normal`` points from geom1 to geom2; ``force_world`` is the force geom1
    exerts on geom2 (N, table frame); ``dist_m`` < 0 is penetration."""

    geom1: int
    geom2: int
    pos: np.ndarray
    normal: np.ndarray
    dist_m: float
    force_world: np.ndarray


_STATE_SPEC = int(mujoco.mjtState.mjSTATE_INTEGRATION) | int(mujoco.mjtState.mjSTATE_WARMSTART)
"""Everything that determines the next step, including the solver warm start (bit-exact replay)."""


@dataclass(frozen=True)
class SimState:
    """Opaque snapshot of a :class:`SimWorld` (see :meth:`SimWorld.get_state`)."""

    physics: np.ndarray
    wrist_target: Pose3D
    hand_goal: np.ndarray
    wrist_settled: bool
    hand_settled: bool
    arm: ArmServoState | None = None


JOINT_MOVE_SPEED_FRACTION = 0.5
"""Peak joint speed of the FR3's joint-space moves, as a fraction of its limits (the servos overshoot a
sudden speed by 10-20 %; the real robot stops on a limit violation)."""
HOME_REACH_TOL_M = 2e-3
HOME_REACH_TOL_RAD = 0.02
"""The FR3 must hold the home wrist pose within these (m, rad) or the world refuses to build."""


def _approach(p: np.ndarray, q: np.ndarray, target: Pose3D, lim: ArmLimits, dt: float) -> bool:
    """Move position ``p`` (3,) and quaternion ``q`` (4,) in place towards ``target`` by at most ``dt`` at
    the speed limits ``lim`` (straight line, shortest rotation); True when they arrived."""
    dp = target.position - p
    dist = float(np.linalg.norm(dp))
    max_step = lim.max_linear_speed_m_s * dt
    if dist > max_step:
        dp *= max_step / dist
    p += dp
    settled = dist <= max_step
    rotvec = quat_to_axis_angle(quat_mul(target.quat, quat_conj(q)))
    ang = float(np.linalg.norm(rotvec))
    max_rot = lim.max_angular_speed_rad_s * dt
    if ang > max_rot:
        rotvec *= max_rot / ang
        settled = False
    if ang > 0:
        qn = quat_mul(axis_angle_to_quat(rotvec), q)
        q[:] = qn / np.linalg.norm(qn)
    return settled


class SimWorld:
    """MuJoCo tabletop world with the tactile Allegro hand on a floating, speed-limited wrist
    (``config.arm == "floating"``) or on the FR3 (``"fr3"``, see :mod:`hardware.sim.arm_servo`)."""

    def __init__(self, scene: Scene, config: WorldConfig | None = None, seed: int = 0):
        self.scene = scene
        self.config = config or WorldConfig()
        self.spec = build_world_spec(scene, self.config)
        self.model = self.spec.compile()
        if apply_com_offsets(self.spec, self.model, scene):
            self.model = self.spec.compile()
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.object_names: tuple[str, ...] = tuple(o.name for o in scene.objects)
        self._obj_body = {n: m.body(object_body_name(n)).id for n in self.object_names}
        self._obj_qadr = {n: int(m.jnt_qposadr[m.joint(object_body_name(n) + "_free").id]) for n in self.object_names}
        self._obj_dadr = {n: int(m.jnt_dofadr[m.joint(object_body_name(n) + "_free").id]) for n in self.object_names}
        self.geom_object_index = np.zeros(m.ngeom, dtype=np.int32)
        """(ngeom,) 0 for non-object geoms, k + 1 for geoms of ``object_names[k]``."""
        body_to_obj = {b: k + 1 for k, b in enumerate(self._obj_body.values())}
        for g in range(m.ngeom):
            self.geom_object_index[g] = body_to_obj.get(int(m.geom_bodyid[g]), 0)
        self.hand_joint_ids = np.array([m.joint(n).id for n in allegro.JOINT_NAMES])
        self.hand_qadr = m.jnt_qposadr[self.hand_joint_ids].copy()
        self.hand_dadr = m.jnt_dofadr[self.hand_joint_ids].copy()
        self.hand_actuator_ids = np.array([m.actuator(n).id for n in allegro.JOINT_NAMES])
        self.tip_site_ids = np.array([m.site(n).id for n in TIP_SITES])
        self.dip_site_ids = np.array([m.site(n).id for n in DIP_SITES])
        self.tip_geom_ids = np.array([m.geom(n).id for n in TIP_GEOMS])
        self.hand_root_id = m.body("hand_root").id
        self._mocap_id = int(m.body_mocapid[m.body("wrist_target").id])
        hand_bodies = body_descendants(m, self.hand_root_id)
        self.is_hand_geom = np.array([int(m.geom_bodyid[g]) in hand_bodies for g in range(m.ngeom)])
        self.arm_servo: Fr3Servo | None = None
        self.is_arm_geom = np.zeros(m.ngeom, dtype=bool)
        """(ngeom,) geoms of the arm's links and mount (not the hand's)."""
        if self.config.arm == "fr3":
            cfg = self.config
            fr3, home = cfg.fr3_at_rest(scene.table.size)
            if home.position_error_m > HOME_REACH_TOL_M or home.rotation_error_rad > HOME_REACH_TOL_RAD:
                raise ConfigError(
                    f"the FR3 at base {list(cfg.fr3.arm.base_position_m)} m cannot hold the home wrist pose "
                    f"{np.round(cfg.home_wrist_pose.position, 3).tolist()} m ({home.position_error_m * 1e3:.0f} mm "
                    "away): move the arm's base or the home pose")
            self.arm_servo = Fr3Servo(m, self.data, fr3, cfg.arm_ik_substeps or cfg.substeps)
            arm_bodies = body_descendants(m, m.body(cfg.fr3.arm.prefix + "link0").id) - hand_bodies
            self.is_arm_geom = np.array([int(m.geom_bodyid[g]) in arm_bodies for g in range(m.ngeom)])
            self._arm_rest = home.q_rad
        else:
            self._hand_qadr_free = int(m.jnt_qposadr[m.joint("hand_free").id])
            self._hand_dadr_free = int(m.jnt_dofadr[m.joint("hand_free").id])
        self.surface_geom_ids = np.array(
            [g for g in range(m.ngeom) if (m.geom(g).name.startswith(("table_", "patch_", "floor")))]
        )
        self.camera_names: tuple[str, ...] = tuple(m.camera(i).name for i in range(m.ncam))
        self.reset(seed)

    # ------------------------------------------------------------------ cameras
    def camera_intrinsics(self, camera: str) -> CameraIntrinsics:
        """Pinhole intrinsics (px) of the world camera ``camera`` at its own resolution (square pixels)."""
        m = self.model
        cam_id = int(m.camera(camera).id)
        width, height = (int(v) for v in m.cam_resolution[cam_id])
        f = 0.5 * height / math.tan(0.5 * math.radians(float(m.cam_fovy[cam_id])))
        return CameraIntrinsics(width, height, f, f, (width - 1) / 2.0, (height - 1) / 2.0)

    def camera_frame(self, camera: str) -> tuple[np.ndarray, np.ndarray]:
        """T_table_camera of the world camera ``camera`` as it is now, in the OpenCV optical frame (x right,
        y down, z forward): rotation (3, 3), its columns the optical axes in the table frame, and position
        (3,) m."""
        cam_id = int(self.model.camera(camera).id)
        return self.data.cam_xmat[cam_id].reshape(3, 3) @ MJ_TO_CV, self.data.cam_xpos[cam_id].copy()

    def camera_pose(self, camera: str) -> Pose3D:
        """:meth:`camera_frame` as a pose."""
        return Pose3D.from_rotation(*self.camera_frame(camera))

    # ------------------------------------------------------------------ time
    @property
    def timestep_s(self) -> float:
        return float(self.model.opt.timestep)

    @property
    def time(self) -> float:
        """Simulated time (s) since the last reset."""
        return float(self.data.time)

    @property
    def control_period_s(self) -> float:
        return 1.0 / self.config.control_hz

    def reset(self, seed: int | None = None) -> None:
        """Objects back to their scene poses, hand and wrist home, time zero. ``seed`` (kept in
        ``self.seed``) seeds the sensor noise streams of rigs built on this world afterwards."""
        if seed is not None:
            self.seed = int(seed)
        mujoco.mj_resetData(self.model, self.data)
        home_q = allegro.clip_to_limits(np.asarray(self.config.home_hand_rad))
        self.data.qpos[self.hand_qadr] = home_q
        self.data.ctrl[self.hand_actuator_ids] = home_q
        self._hand_goal = home_q.copy()
        self._hand_settled = True
        self._wrist_settled = True
        self._wrist_target = self.config.home_wrist_pose
        if self.arm_servo is not None:
            self.arm_servo.place(self._wrist_target, self._arm_rest)
        else:
            self._set_hand_free(self._wrist_target)
        self.data.mocap_pos[self._mocap_id] = self._wrist_target.position
        self.data.mocap_quat[self._mocap_id] = self._wrist_target.quat
        mujoco.mj_forward(self.model, self.data)

    def get_state(self) -> SimState:
        """A full copy of the simulation state (physics, mocap, servo targets) for :meth:`set_state`."""
        buf = np.empty(mujoco.mj_stateSize(self.model, _STATE_SPEC))
        mujoco.mj_getState(self.model, self.data, buf, _STATE_SPEC)
        arm = self.arm_servo.get_state() if self.arm_servo is not None else None
        return SimState(buf, self._wrist_target, self._hand_goal.copy(), self._wrist_settled, self._hand_settled, arm)

    def set_state(self, state: SimState) -> None:
        """Restore a state from :meth:`get_state`: stepping on reproduces the same trajectory."""
        mujoco.mj_setState(self.model, self.data, state.physics, _STATE_SPEC)
        self._wrist_target = state.wrist_target
        self._hand_goal = state.hand_goal.copy()
        self._wrist_settled, self._hand_settled = state.wrist_settled, state.hand_settled
        if self.arm_servo is not None and state.arm is not None:
            self.arm_servo.set_state(state.arm)
        mujoco.mj_forward(self.model, self.data)  # derived quantities (poses, contacts) for readers
        mujoco.mj_setState(self.model, self.data, state.physics, _STATE_SPEC)  # mj_forward moved the warm start

    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps, moving the commanded wrist towards its target within the limits."""
        dt = self.timestep_s
        while n > 0:
            if self._wrist_settled and self._hand_settled:
                mujoco.mj_step(self.model, self.data, nstep=n)
                return
            if not self._wrist_settled:
                self._advance_wrist(dt)
            if not self._hand_settled:
                self._advance_hand_targets(dt)
            mujoco.mj_step(self.model, self.data)
            n -= 1

    def advance(self, duration_s: float) -> None:
        """Advance simulated time by ``duration_s`` (rounded to whole physics steps)."""
        self.step(max(0, int(round(duration_s / self.timestep_s))))

    def step_control(self) -> None:
        """One control period (1/30 s by default)."""
        self.step(self.config.substeps)

    # ------------------------------------------------------------------ wrist
    def _set_hand_free(self, pose: Pose3D) -> None:
        a = self._hand_qadr_free
        self.data.qpos[a:a + 3] = pose.position
        self.data.qpos[a + 3:a + 7] = pose.quat
        self.data.qvel[self._hand_dadr_free:self._hand_dadr_free + 6] = 0.0

    def _advance_wrist(self, dt: float) -> None:
        """One physics step of the wrist servo: the commanded pose (mocap) towards the target within the
        speed limits, and on the FR3 the joint targets that follow it."""
        lim = self.config.arm_limits
        p, q = self.data.mocap_pos[self._mocap_id], self.data.mocap_quat[self._mocap_id]
        servo = self.arm_servo
        if servo is not None and servo.in_joint_move:  # the command follows the joints' wrist pose
            moving = servo.substep(self._commanded_in, dt)
            if servo.commanded_pose is not None:
                p[:], q[:] = servo.commanded_pose.position, servo.commanded_pose.quat
            self._wrist_settled = False if moving else _approach(p, q, self._wrist_target, lim, dt)
            return
        settled = _approach(p, q, self._wrist_target, lim, dt)
        if servo is not None:
            settled = not servo.substep(self._commanded_in, dt) and settled
        self._wrist_settled = settled

    def _commanded_in(self, duration_s: float) -> Pose3D:
        """Where the commanded wrist will be ``duration_s`` from now."""
        p = self.data.mocap_pos[self._mocap_id].copy()
        q = self.data.mocap_quat[self._mocap_id].copy()
        if duration_s > 0:
            _approach(p, q, self._wrist_target, self.config.arm_limits, duration_s)
        return Pose3D(p, q)

    @property
    def wrist_target(self) -> Pose3D:
        """The final target the wrist servo drives to."""
        return self._wrist_target

    def set_wrist_target(self, pose: Pose3D) -> None:
        """Set the wrist target (no validation here: :class:`~hardware.sim.devices.SimArm` validates)."""
        if self.arm_servo is not None:
            self.arm_servo.end_joint_move()
        self._wrist_target = Pose3D(np.array(pose.position, float), np.array(pose.quat, float))
        self._wrist_settled = False

    def move_arm_joints(self, q_goal_rad: np.ndarray, pose: Pose3D) -> None:
        """The FR3 to joint angles ``q_goal_rad`` (7,) by a joint-space move, its wrist then at ``pose``
        (their forward kinematics), every joint arriving together on a smooth profile whose peak joint
        speeds stay under :data:`JOINT_MOVE_SPEED_FRACTION` of the limits and whose mean wrist speeds stay
        under the wrist's linear and angular limits."""
        servo = self.arm_servo
        if servo is None:
            raise RuntimeError("move_arm_joints: the floating wrist has no joints")
        lim = self.config.arm_limits
        now = self.commanded_wrist_pose()
        dq = np.abs(np.asarray(q_goal_rad, float) - servo.joint_targets())
        duration = max(float(np.max(dq / (JOINT_MOVE_SPEED_FRACTION * VELOCITY_LIMIT_RAD_S))) * math.pi / 2,
                       float(np.linalg.norm(pose.position - now.position)) / lim.max_linear_speed_m_s,
                       now.rotation_angle_to(pose) / lim.max_angular_speed_rad_s)
        servo.move_joints(q_goal_rad, duration)
        self._wrist_target = Pose3D(np.array(pose.position, float), np.array(pose.quat, float))
        self._wrist_settled = False

    def hold_wrist(self) -> None:
        """Stop the wrist where the commanded (mocap) pose is now (a joint-space move of the FR3 ends)."""
        if self.arm_servo is not None:
            self.arm_servo.end_joint_move()
        self._wrist_target = self.commanded_wrist_pose()
        self._wrist_settled = True

    def commanded_wrist_pose(self) -> Pose3D:
        """Where the speed-limited servo currently commands the wrist (the mocap body)."""
        return Pose3D(self.data.mocap_pos[self._mocap_id].copy(), self.data.mocap_quat[self._mocap_id].copy())

    def teleport_wrist(self, pose: Pose3D) -> None:
        """Place wrist, target and hand at ``pose`` at once (reset-time use only: ignores speed limits)."""
        if self.arm_servo is not None:  # the nearest pose the arm holds
            pose = self.arm_servo.place(pose, self.arm_servo.joint_positions()).wrist
        else:
            self._set_hand_free(pose)
        self._wrist_target = pose
        self._wrist_settled = True
        self.data.mocap_pos[self._mocap_id] = pose.position
        self.data.mocap_quat[self._mocap_id] = pose.quat
        mujoco.mj_forward(self.model, self.data)

    def wrist_pose(self) -> Pose3D:
        """Measured wrist (hand_root) pose in the table frame."""
        return Pose3D(self.data.xpos[self.hand_root_id].copy(), self.data.xquat[self.hand_root_id].copy())

    def wrist_velocity(self) -> tuple[np.ndarray, np.ndarray]:
        """(linear m/s (3,), angular rad/s (3,)) of the wrist in the table frame."""
        if self.arm_servo is not None:
            v6 = np.zeros(6)
            mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_BODY, self.hand_root_id, v6, 0)
            return v6[3:].copy(), v6[:3].copy()
        a = self._hand_dadr_free
        v = self.data.qvel[a:a + 6]
        R = self.data.xmat[self.hand_root_id].reshape(3, 3)
        return v[:3].copy(), R @ v[3:6]

    def arm_contact_pairs(self) -> tuple[list[str], list[str]]:
        """The arm's contacts now, in one pass: (an arm link - not the hand - with an object or the table, as
        ``"arm geom/other geom"``; two of the arm's own links, as ``"geom/geom"``). None on the floating wrist."""
        if self.arm_servo is None:
            return [], []
        m, d = self.model, self.data
        others, own = [], []
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            if self.is_arm_geom[g1] and self.is_arm_geom[g2]:
                own.append(f"{m.geom(g1).name}/{m.geom(g2).name}")
            elif self.is_arm_geom[g1] or self.is_arm_geom[g2]:
                arm, other = (g1, g2) if self.is_arm_geom[g1] else (g2, g1)
                others.append(f"{m.geom(arm).name}/{m.geom(other).name}")
        return others, own

    def arm_contacts(self) -> list[str]:
        """Contacts of an arm link with an object or the table (:meth:`arm_contact_pairs`)."""
        return self.arm_contact_pairs()[0]

    # ------------------------------------------------------------------ hand
    def _advance_hand_targets(self, dt: float) -> None:
        ctrl = self.data.ctrl[self.hand_actuator_ids]
        step = self.config.max_hand_speed_rad_s * dt
        err = self._hand_goal - ctrl
        self.data.ctrl[self.hand_actuator_ids] = ctrl + np.clip(err, -step, step)
        self._hand_settled = bool(np.all(np.abs(err) <= step))

    def set_hand_targets(self, q_rad: np.ndarray) -> None:
        """Joint goals (16,) rad; the position-actuator setpoints move to them at <= the joint speed limit."""
        self._hand_goal = np.asarray(q_rad, dtype=float).copy()
        self._hand_settled = False

    def hold_hand(self) -> None:
        """Stop the fingers where they are now."""
        q = self.hand_positions()
        self._hand_goal = q
        self.data.ctrl[self.hand_actuator_ids] = q
        self._hand_settled = True

    def hand_targets(self) -> np.ndarray:
        """The joint goals being tracked (16,) rad."""
        return self._hand_goal.copy()

    def hand_positions(self) -> np.ndarray:
        """A_hand (16,) rad."""
        return self.data.qpos[self.hand_qadr].copy()

    def hand_velocities(self) -> np.ndarray:
        return self.data.qvel[self.hand_dadr].copy()

    def hand_efforts(self) -> np.ndarray:
        """Actuator torques (16,) N m."""
        return self.data.actuator_force[self.hand_actuator_ids].copy()

    def hand_joint_positions(self) -> np.ndarray:
        """P_hand (16, 3): joint anchor positions (m, table frame)."""
        return self.data.xanchor[self.hand_joint_ids].copy()

    def tip_positions(self) -> np.ndarray:
        """P_TIP (4, 3): fingertip cap centres (m)."""
        return self.data.site_xpos[self.tip_site_ids].copy()

    def dip_positions(self) -> np.ndarray:
        """P_DIP (4, 3): distal joint positions (m)."""
        return self.data.site_xpos[self.dip_site_ids].copy()

    def tip_frames(self) -> np.ndarray:
        """(4, 3, 3) fingertip sensor frame rotations (columns are the frame axes in the table frame)."""
        return self.data.site_xmat[self.tip_site_ids].reshape(4, 3, 3).copy()

    # ------------------------------------------------------------------ objects
    def _require_object(self, name: str) -> None:
        if name not in self._obj_body:
            raise RegistryError(f"unknown object {name!r}; objects in scene {self.scene.name!r}: {list(self.object_names)}")

    def object_pose(self, name: str) -> Pose3D:
        """Full pose of an object's frame (table frame)."""
        self._require_object(name)
        b = self._obj_body[name]
        return Pose3D(self.data.xpos[b].copy(), self.data.xquat[b].copy())

    def object_poses(self) -> dict[str, Pose3D]:
        return {n: self.object_pose(n) for n in self.object_names}

    def object_velocity(self, name: str) -> np.ndarray:
        """(6,) linear (m/s, table frame) and angular (rad/s, body frame) velocity."""
        self._require_object(name)
        a = self._obj_dadr[name]
        return self.data.qvel[a:a + 6].copy()

    def set_object_pose(self, name: str, pose: Pose2D | Pose3D) -> None:
        """Place an object (a Pose2D rests it on the table) and zero its velocity."""
        self._require_object(name)
        if isinstance(pose, Pose2D):
            obj = self.scene.object(name)
            pose = Pose3D(np.array([pose.x, pose.y, obj.rest_height()]),
                          np.array([math.cos(pose.yaw / 2), 0, 0, math.sin(pose.yaw / 2)]))
        a = self._obj_qadr[name]
        self.data.qpos[a:a + 3] = pose.position
        self.data.qpos[a + 3:a + 7] = pose.quat
        d = self._obj_dadr[name]
        self.data.qvel[d:d + 6] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def set_object_velocity(self, name: str, linear_m_s: np.ndarray, angular_rad_s: np.ndarray | None = None) -> None:
        """Give an object a velocity (linear in the table frame, angular in its body frame)."""
        self._require_object(name)
        d = self._obj_dadr[name]
        self.data.qvel[d:d + 3] = np.asarray(linear_m_s, dtype=float)
        self.data.qvel[d + 3:d + 6] = 0.0 if angular_rad_s is None else np.asarray(angular_rad_s, dtype=float)

    def object_geom_ids(self, name: str) -> np.ndarray:
        self._require_object(name)
        return np.flatnonzero(self.geom_object_index == self.object_names.index(name) + 1)

    # ------------------------------------------------------------------ contacts
    def contacts(self) -> list[ContactInfo]:
        """All active contacts with their forces."""
        m, d = self.model, self.data
        out = []
        f6 = np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            if c.efc_address < 0:  # excluded / inactive
                continue
            mujoco.mj_contactForce(m, d, i, f6)
            frame = c.frame.reshape(3, 3)
            out.append(ContactInfo(int(c.geom1), int(c.geom2), c.pos.copy(), frame[0].copy(), float(c.dist),
                                   frame.T @ f6[:3]))
        return out

    def self_collisions(self, min_penetration_m: float = 0.0) -> list[tuple[str, str, float]]:
        """Hand-hand contacts as (geom1 name, geom2 name, penetration m)."""
        m = self.model
        out = []
        for c in self.contacts():
            if self.is_hand_geom[c.geom1] and self.is_hand_geom[c.geom2] and -c.dist_m >= min_penetration_m:
                out.append((m.geom(c.geom1).name, m.geom(c.geom2).name, -c.dist_m))
        return out

    def max_penetration(self) -> tuple[float, str]:
        """Deepest contact penetration (m, >= 0) and a description of the pair."""
        worst, desc = 0.0, ""
        for c in self.contacts():
            if -c.dist_m > worst:
                worst = -c.dist_m
                desc = f"{self.model.geom(c.geom1).name} / {self.model.geom(c.geom2).name}"
        return worst, desc

    def has_nan(self) -> bool:
        d = self.data
        return not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel)) and np.all(np.isfinite(d.qacc)))

    def geom_name(self, g: int) -> str:
        return self.model.geom(g).name

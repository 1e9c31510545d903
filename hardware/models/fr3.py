"""The Franka FR3 arm built in code with ``mujoco.MjSpec`` from ``shared/reference/franka_fr3.md``.

No mesh or model file is read. Element names (with the config's ``prefix``, ``fr3_`` by default): bodies
``fr3_link0`` (the base, fixed to its parent) .. ``fr3_link7`` and ``fr3_flange``; hinge joints and their
position actuators ``fr3_joint1`` .. ``fr3_joint7``; the site ``fr3_flange`` on the flange face (z out of
the flange, where the hand's palm points); geoms ``fr3_link<i>_<part>`` (collision) and
``fr3_link<i>_<part>_visual``.

**Kinematics.** Each link body is placed by Franka's modified DH parameters
(:mod:`hardware.models.fr3_kinematics`): ``pos = (a, -sin(alpha) d, cos(alpha) d)``, ``quat = Rx(alpha)``,
and every joint turns about its link's z axis, so the MuJoCo flange equals
:func:`fr3_forward_kinematics` (the tests pin this to 1e-6).

**Collision geoms** (group 3, semi-transparent) are capsules, plus a box for the base, sized to enclose
the real link shells with a margin: radius 70 mm on the column, shoulder, upper arm and elbow (links 1-4;
the shells are about 60 mm in radius), 65 mm on the forearm and wrist (links 4-6), 60 mm on the wrist
offset, 45 mm on the flange link and 30 mm on the strut at the forearm's wrist end. The real link shells are not part of the reference, so these sizes are
estimates from Franka's published outer dimensions, chosen on the large side. Where a shell ends along a
link is chosen so that the capsules of non-adjacent links stay apart at the home posture and over most
of the joint ranges (see :data:`LINK_CAPSULES_M`).

**Self-collision** is on between non-adjacent links only: the six adjacent pairs (link0-link1 ..
link6-link7) overlap by construction at every joint and get explicit contact excludes (MuJoCo's
parent-child filter would cover them too, but the excludes do not depend on the host's flags). Arm geoms
have ``contype = COLLIDE_ARM`` and collide with the table (``COLLIDE_SURFACE``) and objects
(``COLLIDE_OBJECT``) of the world builder's bit scheme, not with the hand.

**Inertia.** Each link's mass (reference) is spread over its collision capsules by volume and MuJoCo
derives the inertia from them (compiler ``inertiafromgeom`` auto or true, MuJoCo's default). The
reference gives masses, not inertia tensors or centres of mass, so these are uniform-solid
approximations. The base has no mass: it is fixed to its parent.

**Servos.** One position actuator per joint, ``kp`` from the reference and ``kv = kp / 10``, control
range = joint range, force clamped to the joint torque limit. Stiff servos need an implicit integrator:
a standalone spec gets ``implicitfast`` at 2 ms; a host spec keeps its own options (the world builder
already uses ``implicitfast``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from .allegro_hand import COLLIDE_OBJECT, COLLIDE_SURFACE
from .fr3_kinematics import (
    ARMATURE_KGM2,
    DAMPING_NMS_PER_RAD,
    FLANGE_OFFSET_M,
    FRICTIONLOSS_NM,
    HOME_RAD,
    JOINT_LOWER_RAD,
    JOINT_UPPER_RAD,
    KP_NM_PER_RAD,
    LINK_MASS_KG,
    MDH_A_M,
    MDH_ALPHA_RAD,
    MDH_D_M,
    N_JOINTS,
    TORQUE_LIMIT_NM,
    fr3_forward_kinematics,
    rpy_matrix,
)

__all__ = [
    "COLLIDE_ARM",
    "COLLISION_GROUP",
    "Fr3Build",
    "Fr3Config",
    "VISUAL_GROUP",
    "build_fr3",
    "fr3_base_transform",
    "fr3_forward_kinematics",
]

COLLIDE_ARM = 16
"""Collision bit of the arm's geoms, next to the world builder's surface/object/hand/self bits."""
VISUAL_GROUP = 2
KV_PER_KP_S = 0.1
"""Default servo damping per stiffness (s): the reference's kv = kp / 10."""
COLLISION_GROUP = 3

BASE_BOX_M = ((-0.035, 0.0, 0.07), (0.11, 0.095, 0.07))
"""Base (link0) collision box in the base frame: centre and half sizes (m); x in [-0.145, 0.075] (the
cable outlet is at -x), z in [0, 0.14] (the base ends where link1's shell begins)."""

LINK_CAPSULES_M: dict[int, tuple[tuple[str, tuple[float, ...], float], ...]] = {
    1: (("column", (0.0, 0.0, -0.19, 0.0, 0.0, -0.09), 0.07),),
    2: (("shoulder", (0.0, 0.0, -0.05, 0.0, 0.0, 0.05), 0.07),
        ("upper_arm", (0.0, 0.0, 0.0, 0.0, -0.13, 0.0), 0.07)),
    3: (("upper_arm", (0.0, 0.0, -0.186, 0.0, 0.0, 0.0), 0.07),
        ("elbow", (0.0, 0.0, 0.0, 0.0825, 0.0, 0.0), 0.07)),
    4: (("elbow", (0.0, 0.0, -0.03, 0.0, 0.0, 0.03), 0.07),
        ("forearm", (0.0, 0.0, 0.0, -0.0825, 0.145, 0.0), 0.065)),
    5: (("forearm", (0.0, 0.0, -0.239, 0.0, 0.0, -0.18), 0.065),
        ("strut", (0.0, 0.075, -0.18, 0.0, 0.075, -0.06), 0.03)),
    6: (("wrist", (0.0, 0.0, -0.03, 0.0, 0.0, 0.03), 0.065),
        ("offset", (0.0, 0.0, 0.0, 0.088, 0.0, 0.0), 0.06)),
    7: (("flange", (0.0, 0.0, -0.03, 0.0, 0.0, FLANGE_OFFSET_M - 0.045), 0.045),),
}
"""Collision capsules per link (1..7) in that link's frame: part name, ``fromto`` (x1 y1 z1 x2 y2 z2, m)
and radius (m). Link2 covers the shoulder and the first 130 mm of the upper arm, link3 the rest of it and
the elbow; link4 the elbow and the start of the forearm, link5 the forearm up to 180 mm before the wrist
centre and then a thin strut on its +y side (where link7 folds in when joint 6 is large, the real shell
is recessed), link6 the wrist and the 88 mm offset to joint 7, link7 from behind joint 7 to the flange
face. Where a part ends is set so that non-adjacent capsules stay apart over each joint's whole range
from home, except joint 6 above about 3.9 rad (link7 then touches the forearm)."""

JOINT_RING_HALF_HEIGHT_M = 0.012
FLANGE_DISC = (0.0315, 0.004)
"""Visual flange disc: radius and half height (m), flush with the flange face."""


def _tuple7(name: str, values) -> tuple[float, ...]:
    out = tuple(float(v) for v in values)
    if len(out) != N_JOINTS:
        raise ValueError(f"Fr3Config.{name}: expected 7 values, got {len(out)}")
    return out


@dataclass(frozen=True)
class Fr3Config:
    """The simulated FR3. Per-joint tuples have 7 entries, joint 1 first; SI units as in the names."""

    prefix: str = "fr3_"
    """Prefix of every element name (bodies, joints, actuators, geoms, sites)."""
    base_position_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Base (link0) origin in the parent frame (the table frame in the world): the centre of the base's
    mounting face (m). A per-rig calibration value: set it from the scene or hardware configuration."""
    base_rpy_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Base orientation in the parent frame, ``Rz(yaw) Ry(pitch) Rx(roll)`` of (roll, pitch, yaw) (rad)."""
    home_rad: tuple[float, ...] = HOME_RAD
    """Home joint angles (rad): the standalone keyframe ``home`` and :meth:`Fr3Build.set_home`."""
    kp_nm_per_rad: tuple[float, ...] = KP_NM_PER_RAD
    """Position-servo stiffness (N m/rad)."""
    kv_nms_per_rad: tuple[float, ...] | None = None
    """Position-servo damping (N m s/rad); ``None``: kp / 10 as in the reference."""
    damping_nms_per_rad: tuple[float, ...] = DAMPING_NMS_PER_RAD
    armature_kgm2: tuple[float, ...] = ARMATURE_KGM2
    frictionloss_nm: tuple[float, ...] = FRICTIONLOSS_NM
    torque_limited: bool = True
    """Clamp each servo's torque to the joint torque limit (87 N m on joints 1-4, 12 N m on 5-7)."""
    visual_geoms: bool = True
    """Add the white/grey visual geoms (group 2, no contacts, no mass)."""
    self_collision: bool = True
    """Contacts between non-adjacent arm links."""
    contype: int = COLLIDE_ARM
    conaffinity: int = COLLIDE_SURFACE | COLLIDE_OBJECT
    """Collision bits of the arm geoms; ``COLLIDE_ARM`` is added to ``conaffinity`` for self-collision."""
    link_friction: float = 0.5
    rgba_link: tuple[float, float, float, float] = (0.93, 0.93, 0.92, 1.0)
    rgba_joint: tuple[float, float, float, float] = (0.25, 0.25, 0.27, 1.0)
    rgba_collision: tuple[float, float, float, float] = (0.8, 0.3, 0.3, 0.25)

    def __post_init__(self) -> None:
        for name in ("home_rad", "kp_nm_per_rad", "damping_nms_per_rad", "armature_kgm2", "frictionloss_nm"):
            object.__setattr__(self, name, _tuple7(name, getattr(self, name)))
        if self.kv_nms_per_rad is not None:
            object.__setattr__(self, "kv_nms_per_rad", _tuple7("kv_nms_per_rad", self.kv_nms_per_rad))
        home = np.asarray(self.home_rad)
        if np.any(home < JOINT_LOWER_RAD) or np.any(home > JOINT_UPPER_RAD):
            raise ValueError(f"Fr3Config.home_rad {self.home_rad} is outside the joint ranges")

    def kv(self) -> tuple[float, ...]:
        """Servo damping per joint (N m s/rad)."""
        if self.kv_nms_per_rad is not None:
            return self.kv_nms_per_rad
        return tuple(KV_PER_KP_S * kp for kp in self.kp_nm_per_rad)


def fr3_base_transform(config: Fr3Config) -> np.ndarray:
    """The base (link0) pose in its parent frame (the table frame), shape (4, 4), metres."""
    t = np.eye(4)
    t[:3, :3] = rpy_matrix(config.base_rpy_rad)
    t[:3, 3] = config.base_position_m
    return t


@dataclass
class Fr3Build:
    """What :func:`build_fr3` added: the spec, the base and flange bodies, and element names."""

    spec: mujoco.MjSpec
    base: mujoco.MjsBody
    flange: mujoco.MjsBody
    link_names: tuple[str, ...]
    """link0 .. link7 body names (8)."""
    joint_names: tuple[str, ...]
    actuator_names: tuple[str, ...]
    flange_site: str
    home_rad: tuple[float, ...]

    def qpos_addresses(self, model: mujoco.MjModel) -> np.ndarray:
        """qpos indices of the 7 joints in a compiled ``model``, shape (7,)."""
        return np.array([model.joint(n).qposadr[0] for n in self.joint_names])

    def dof_addresses(self, model: mujoco.MjModel) -> np.ndarray:
        """qvel indices of the 7 joints, shape (7,)."""
        return np.array([model.joint(n).dofadr[0] for n in self.joint_names])

    def actuator_ids(self, model: mujoco.MjModel) -> np.ndarray:
        """Actuator indices of the 7 servos, shape (7,)."""
        return np.array([model.actuator(n).id for n in self.actuator_names])

    def set_home(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Arm joints and servo targets to the home posture, zero joint velocity (no mj_forward)."""
        home = np.asarray(self.home_rad)
        data.qpos[self.qpos_addresses(model)] = home
        data.qvel[self.dof_addresses(model)] = 0.0
        data.ctrl[self.actuator_ids(model)] = home


def _quat_x(angle_rad: float) -> list[float]:
    return [math.cos(angle_rad / 2), math.sin(angle_rad / 2), 0.0, 0.0]


def _capsule_volume_m3(fromto, radius: float) -> float:
    length = float(np.linalg.norm(np.subtract(fromto[3:], fromto[:3])))
    return math.pi * radius**2 * length + 4.0 / 3.0 * math.pi * radius**3


def _collision_masks(cfg: Fr3Config) -> tuple[int, int]:
    return cfg.contype, cfg.conaffinity | (COLLIDE_ARM if cfg.self_collision else 0)


def _add_link_geoms(body, name: str, link: int, cfg: Fr3Config) -> None:
    contype, conaffinity = _collision_masks(cfg)
    parts = LINK_CAPSULES_M[link]
    volumes = [_capsule_volume_m3(ft, r) for _, ft, r in parts]
    for (part, fromto, radius), vol in zip(parts, volumes, strict=True):
        body.add_geom(
            name=f"{name}_{part}", type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=list(fromto), size=[radius, 0, 0],
            mass=LINK_MASS_KG[link - 1] * vol / sum(volumes), group=COLLISION_GROUP,
            rgba=list(cfg.rgba_collision), contype=contype, conaffinity=conaffinity,
            friction=[cfg.link_friction, 0.005, 0.0001],
        )
        if cfg.visual_geoms:
            body.add_geom(
                name=f"{name}_{part}_visual", type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=list(fromto),
                size=[radius - 0.008, 0, 0], mass=0.0, density=0.0, group=VISUAL_GROUP,
                rgba=list(cfg.rgba_link), contype=0, conaffinity=0,
            )
    if cfg.visual_geoms:
        ring_radius = max(r for _, _, r in parts) - 0.006
        body.add_geom(
            name=f"{name}_ring_visual", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[ring_radius, JOINT_RING_HALF_HEIGHT_M, 0], mass=0.0, density=0.0, group=VISUAL_GROUP,
            rgba=list(cfg.rgba_joint), contype=0, conaffinity=0,
        )


def _add_base(parent, cfg: Fr3Config):
    base_quat = np.zeros(4)
    mujoco.mju_mat2Quat(base_quat, rpy_matrix(cfg.base_rpy_rad).reshape(-1))
    name = f"{cfg.prefix}link0"
    base = parent.add_body(name=name, pos=list(cfg.base_position_m), quat=list(base_quat))
    contype, conaffinity = _collision_masks(cfg)
    centre, half = BASE_BOX_M
    base.add_geom(
        name=f"{name}_base", type=mujoco.mjtGeom.mjGEOM_BOX, pos=list(centre), size=list(half), mass=0.0,
        density=0.0, group=COLLISION_GROUP, rgba=list(cfg.rgba_collision), contype=contype,
        conaffinity=conaffinity, friction=[cfg.link_friction, 0.005, 0.0001],
    )
    if cfg.visual_geoms:
        base.add_geom(
            name=f"{name}_base_visual", type=mujoco.mjtGeom.mjGEOM_BOX, pos=list(centre),
            size=[h - 0.006 for h in half], mass=0.0, density=0.0, group=VISUAL_GROUP,
            rgba=list(cfg.rgba_link), contype=0, conaffinity=0,
        )
        base.add_geom(
            name=f"{name}_plate_visual", type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=[centre[0], centre[1], 0.006], size=[half[0], half[1], 0.006], mass=0.0, density=0.0,
            group=VISUAL_GROUP, rgba=list(cfg.rgba_joint), contype=0, conaffinity=0,
        )
    return base


def _add_joint_and_servo(spec: mujoco.MjSpec, body, i: int, cfg: Fr3Config) -> tuple[str, str]:
    name = f"{cfg.prefix}joint{i + 1}"
    lo, hi = float(JOINT_LOWER_RAD[i]), float(JOINT_UPPER_RAD[i])
    body.add_joint(
        name=name, type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1], range=[lo, hi],
        limited=mujoco.mjtLimited.mjLIMITED_TRUE, damping=cfg.damping_nms_per_rad[i],
        armature=cfg.armature_kgm2[i], frictionloss=cfg.frictionloss_nm[i],
    )
    act = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    act.set_to_position(kp=cfg.kp_nm_per_rad[i], kv=cfg.kv()[i])
    act.ctrlrange = [lo, hi]
    act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    if cfg.torque_limited:
        tau = float(TORQUE_LIMIT_NM[i])
        act.forcerange = [-tau, tau]
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    return name, name


def _add_flange(link7, cfg: Fr3Config):
    name = f"{cfg.prefix}flange"
    flange = link7.add_body(name=name, pos=[0, 0, FLANGE_OFFSET_M])
    flange.add_site(name=name, size=[0.005, 0, 0], rgba=[0.1, 0.6, 1.0, 1.0], group=VISUAL_GROUP)
    if cfg.visual_geoms:
        radius, half_h = FLANGE_DISC
        flange.add_geom(
            name=f"{name}_disc_visual", type=mujoco.mjtGeom.mjGEOM_CYLINDER, pos=[0, 0, -half_h],
            size=[radius, half_h, 0], mass=0.0, density=0.0, group=VISUAL_GROUP, rgba=list(cfg.rgba_joint),
            contype=0, conaffinity=0,
        )
    return flange


def build_fr3(spec: mujoco.MjSpec | None = None, config: Fr3Config | None = None, parent=None) -> Fr3Build:
    """Add the FR3 to ``spec`` under ``parent`` (default: the world body), or build a standalone spec.

    A standalone spec (``spec=None``) also gets ``implicitfast`` at 2 ms, gravity along -z and a keyframe
    ``home`` (qpos and ctrl). Angles are radians: this sets ``spec.compiler.degree = False``.
    """
    cfg = config or Fr3Config()
    standalone = spec is None
    if spec is None:
        spec = mujoco.MjSpec()
        spec.modelname = "fr3"
        spec.option.timestep = 0.002
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.compiler.degree = False
    parent = spec.worldbody if parent is None else parent

    base = _add_base(parent, cfg)
    links, joints = [base.name], []
    body = base
    for i in range(N_JOINTS):
        a, alpha, d = MDH_A_M[i], MDH_ALPHA_RAD[i], MDH_D_M[i]
        name = f"{cfg.prefix}link{i + 1}"
        body = body.add_body(name=name, pos=[a, -math.sin(alpha) * d, math.cos(alpha) * d], quat=_quat_x(alpha))
        joints.append(_add_joint_and_servo(spec, body, i, cfg)[0])
        _add_link_geoms(body, name, i + 1, cfg)
        links.append(name)
    flange = _add_flange(body, cfg)
    for a, b in zip(links[:-1], links[1:], strict=True):
        spec.add_exclude(name=f"{a}__{b}", bodyname1=a, bodyname2=b)

    if standalone:
        spec.add_key(name="home", qpos=list(cfg.home_rad), ctrl=list(cfg.home_rad))
    return Fr3Build(
        spec=spec, base=base, flange=flange, link_names=tuple(links), joint_names=tuple(joints),
        actuator_names=tuple(joints), flange_site=flange.name, home_rad=cfg.home_rad,
    )

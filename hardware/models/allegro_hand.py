"""The project's own model of the Allegro right hand with tactile fingertips, built with MjSpec.

Numbers come from ``shared/reference/allegro_hand.md`` (Allegro V3/V4 link geometry). No model files
are downloaded or read.

Frames:
* ``hand_root`` (the **wrist** frame, R_wrist/T_wrist of the paper): the mounting flange at the bottom of
  the palm; +z along the fingers, +x towards the palmar side (the side the fingers flex towards and
  the thumb sits on), +y towards the index finger.
* ``palm``: the reference palm frame of the kinematic facts, ``PALM_OFFSET_M`` above the flange.
* Per finger ``f`` in (ff, mf, rf, th): bodies ``{f}_base``, ``{f}_proximal``, ``{f}_medial``,
  ``{f}_distal``, hinge joints ``{f}_j0..{f}_j3``, position actuators of the same names, the tactile
  fingertip geom ``{f}_tip_geom`` (a capsule of radius r = 12 mm), and sites ``{f}_tip`` (P_TIP: the
  centre of the tip's hemispherical cap, so a contact lies r away from it) and ``{f}_dip`` (P_DIP: the
  distal joint). The ``{f}_tip`` site is also the tactile sensor frame of :mod:`hardware.tactile_layout`.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from .. import allegro

PALM_OFFSET_M = 0.095
"""Palm reference frame above the flange (m): the palm box spans z in [-0.095, 0] of the palm frame."""

FLANGE_RADIUS_M = 0.03
FLANGE_HALF_HEIGHT_M = 0.005
"""The wrist mounting flange, a short aluminium cylinder below the palm."""

PALM_BOX_HALF = (0.0204, 0.0565, 0.0475)
PALM_BOX_POS = (-0.0093, 0.0, -0.0475)
PALM_MASS_KG = 0.4154

FINGER_BASE_POS = {
    "ff": ((0.0, 0.0435, -0.001542), (0.999048, -0.0436194, 0.0, 0.0)),
    "mf": ((0.0, 0.0, 0.0007), (1.0, 0.0, 0.0, 0.0)),
    "rf": ((0.0, -0.0435, -0.001542), (0.999048, 0.0436194, 0.0, 0.0)),
}
LINK_HALF_XY = (0.0098, 0.01375)
FINGER_LINK_HALF_Z = {"base": 0.0082, "proximal": 0.027, "medial": 0.0192, "distal": 0.008}
FINGER_CHILD_OFFSET_Z = {"proximal": 0.0164, "medial": 0.054, "distal": 0.0384}
FINGER_TIP_CAPSULE = (allegro.FINGERTIP_RADIUS_M, 0.01, 0.019)  # radius, half-length, centre z on distal

THUMB_BASE = ((-0.0182, 0.019333, -0.045987), (0.477714, -0.521334, -0.521334, -0.477714))
THUMB_BASE_BOX = ((0.0179, 0.017, 0.02275), (-0.0179, 0.009, 0.0145))
THUMB_PROXIMAL_POS = (-0.027, 0.005, 0.0399)
THUMB_LINK_HALF_Z = {"proximal": 0.00885, "medial": 0.0257, "distal": 0.0157}
THUMB_CHILD_OFFSET_Z = {"medial": 0.0177, "distal": 0.0514}
THUMB_TIP_CAPSULE = (allegro.FINGERTIP_RADIUS_M, 0.008, 0.035)

LINK_DENSITY = 800.0
"""Link density (kg/m^3) from the kinematic facts."""

# Collision bit masks shared with the world builder (see world.py).
COLLIDE_SURFACE = 1
COLLIDE_OBJECT = 2
COLLIDE_HAND = 4
COLLIDE_SELF = 8


@dataclass(frozen=True)
class HandModelConfig:
    """Dynamics of the simulated hand. Gains are per joint, SI units (N m/rad, N m s/rad, kg m^2)."""

    kp_nm_per_rad: float = 10.0
    damping_nms_per_rad: float = 0.3
    armature_kgm2: float = 0.002
    torque_limited: bool = True
    """Clamp actuator torque to the V4 driver's PWM-derived limits (:data:`allegro.MAX_TORQUE_NM`)."""
    tip_friction: float = 1.2
    """Sliding friction of the elastomer fingertips."""
    link_friction: float = 0.5
    tip_solref: tuple[float, float] = (0.004, 1.0)
    tip_solimp: tuple[float, float, float, float, float] = (0.25, 0.95, 0.006, 0.5, 1.0)
    """Soft elastomer contact of the fingertips, calibrated so that the penetration (the indentation G of
    eq. 4) grows with the normal force like a silicone pad: about 1 mm at 1.2 N, 2 mm at 5 N, 2.7 mm at
    12 N (``tests/hardware/sim/test_tactile_model.py`` pins the curve)."""
    self_collision: bool = True
    rgba_link: tuple[float, float, float, float] = (0.15, 0.15, 0.17, 1.0)
    rgba_tip: tuple[float, float, float, float] = (0.9, 0.9, 0.85, 1.0)


def _box(body, name: str, half, pos, cfg: HandModelConfig, contype: int, conaffinity: int) -> None:
    body.add_geom(
        name=name, type=mujoco.mjtGeom.mjGEOM_BOX, size=list(half), pos=list(pos), rgba=list(cfg.rgba_link),
        density=LINK_DENSITY, friction=[cfg.link_friction, 0.005, 0.0001], contype=contype,
        conaffinity=conaffinity,
    )


def _masks(cfg: HandModelConfig) -> tuple[int, int]:
    contype = COLLIDE_HAND | (COLLIDE_SELF if cfg.self_collision else 0)
    conaffinity = COLLIDE_SURFACE | COLLIDE_OBJECT | (COLLIDE_SELF if cfg.self_collision else 0)
    return contype, conaffinity


def _joint(body, spec: mujoco.MjSpec, name: str, axis, idx: int, cfg: HandModelConfig) -> None:
    lo, hi = float(allegro.JOINT_LOWER_RAD[idx]), float(allegro.JOINT_UPPER_RAD[idx])
    body.add_joint(
        name=name, type=mujoco.mjtJoint.mjJNT_HINGE, axis=list(axis), range=[lo, hi],
        damping=cfg.damping_nms_per_rad, armature=cfg.armature_kgm2,
    )
    act = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    act.set_to_position(kp=cfg.kp_nm_per_rad)
    act.ctrlrange = [lo, hi]
    act.ctrllimited = True
    if cfg.torque_limited:
        tau = float(allegro.MAX_TORQUE_NM[idx])
        act.forcerange = [-tau, tau]
        act.forcelimited = True


def _tip(body, prefix: str, capsule, cfg: HandModelConfig, contype: int, conaffinity: int) -> None:
    radius, half_len, zc = capsule
    body.add_geom(
        name=f"{prefix}_tip_geom", type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[radius, half_len, 0],
        pos=[0, 0, zc], rgba=list(cfg.rgba_tip), density=LINK_DENSITY,
        friction=[cfg.tip_friction, 0.01, 0.0001], solref=list(cfg.tip_solref), solimp=list(cfg.tip_solimp),
        contype=contype, conaffinity=conaffinity, priority=1,
    )
    body.add_site(name=f"{prefix}_tip", pos=[0, 0, zc + half_len], size=[0.002, 0, 0], rgba=[1, 0, 0, 1])
    body.add_site(name=f"{prefix}_dip", pos=[0, 0, 0], size=[0.002, 0, 0], rgba=[0, 0, 1, 1])


def add_allegro_hand(spec: mujoco.MjSpec, parent, cfg: HandModelConfig | None = None):
    """Add the hand under ``parent`` (a body of ``spec``); returns the ``hand_root`` body.

    ``hand_root`` gets no joint here: the world builder decides how the wrist moves. Joint ranges are
    radians, so this switches the spec's compiler to radians (``compiler.degree = False``).
    """
    cfg = cfg or HandModelConfig()
    spec.compiler.degree = False
    contype, conaffinity = _masks(cfg)
    root = parent.add_body(name="hand_root", gravcomp=1.0)
    root.add_geom(
        name="flange_geom", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[FLANGE_RADIUS_M, FLANGE_HALF_HEIGHT_M, 0],
        pos=[0, 0, FLANGE_HALF_HEIGHT_M], rgba=[0.6, 0.6, 0.62, 1], density=2700.0, contype=contype,
        conaffinity=conaffinity & ~COLLIDE_SELF,
    )
    palm = root.add_body(name="palm", pos=[0, 0, PALM_OFFSET_M], gravcomp=1.0)
    palm_vol = 8 * np.prod(PALM_BOX_HALF)
    palm.add_geom(
        name="palm_geom", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(PALM_BOX_HALF), pos=list(PALM_BOX_POS),
        rgba=list(cfg.rgba_link), density=PALM_MASS_KG / palm_vol, friction=[cfg.link_friction, 0.005, 0.0001],
        contype=contype, conaffinity=conaffinity,
    )
    palm.add_site(name="palm_center", pos=[-0.0093, 0, -0.0475], size=[0.003, 0, 0])

    for fi, prefix in enumerate(("ff", "mf", "rf")):
        pos, quat = FINGER_BASE_POS[prefix]
        j = 4 * fi
        base = palm.add_body(name=f"{prefix}_base", pos=list(pos), quat=list(quat), gravcomp=1.0)
        _joint(base, spec, f"{prefix}_j0", (0, 0, 1), j, cfg)
        _box(base, f"{prefix}_base_geom", (*LINK_HALF_XY, FINGER_LINK_HALF_Z["base"]),
             (0, 0, FINGER_LINK_HALF_Z["base"]), cfg, contype, conaffinity)
        parent_body = base
        for k, link in enumerate(("proximal", "medial", "distal"), start=1):
            body = parent_body.add_body(name=f"{prefix}_{link}", pos=[0, 0, FINGER_CHILD_OFFSET_Z[link]], gravcomp=1.0)
            _joint(body, spec, f"{prefix}_j{k}", (0, 1, 0), j + k, cfg)
            hz = FINGER_LINK_HALF_Z[link]
            _box(body, f"{prefix}_{link}_geom", (*LINK_HALF_XY, hz), (0, 0, hz), cfg, contype, conaffinity)
            parent_body = body
        _tip(parent_body, prefix, FINGER_TIP_CAPSULE, cfg, contype, conaffinity)

    pos, quat = THUMB_BASE
    th_base = palm.add_body(name="th_base", pos=list(pos), quat=list(quat), gravcomp=1.0)
    _joint(th_base, spec, "th_j0", (-1, 0, 0), 12, cfg)
    _box(th_base, "th_base_geom", THUMB_BASE_BOX[0], THUMB_BASE_BOX[1], cfg, contype, conaffinity)
    th_prox = th_base.add_body(name="th_proximal", pos=list(THUMB_PROXIMAL_POS), gravcomp=1.0)
    _joint(th_prox, spec, "th_j1", (0, 0, 1), 13, cfg)
    hz = THUMB_LINK_HALF_Z["proximal"]
    _box(th_prox, "th_proximal_geom", (*LINK_HALF_XY, hz), (0, 0, hz), cfg, contype, conaffinity)
    parent_body = th_prox
    for k, link in enumerate(("medial", "distal"), start=2):
        body = parent_body.add_body(name=f"th_{link}", pos=[0, 0, THUMB_CHILD_OFFSET_Z[link]], gravcomp=1.0)
        _joint(body, spec, f"th_j{k}", (0, 1, 0), 12 + k, cfg)
        hz = THUMB_LINK_HALF_Z[link]
        _box(body, f"th_{link}_geom", (*LINK_HALF_XY, hz), (0, 0, hz), cfg, contype, conaffinity)
        parent_body = body
    _tip(parent_body, "th", THUMB_TIP_CAPSULE, cfg, contype, conaffinity)
    return root


TIP_SITES = tuple(f"{allegro.FINGER_PREFIX[f]}_tip" for f in allegro.FINGERS)
DIP_SITES = tuple(f"{allegro.FINGER_PREFIX[f]}_dip" for f in allegro.FINGERS)
TIP_GEOMS = tuple(f"{allegro.FINGER_PREFIX[f]}_tip_geom" for f in allegro.FINGERS)

"""A kinematic-only model of the Allegro hand on a 6-DoF floating wrist, for inverse kinematics.

Built with the same hand builder as the simulated world (:func:`hardware.sim.hand.add_allegro_hand`),
so link lengths, joint axes, limits and the ``{f}_tip`` / ``{f}_dip`` sites are identical. The wrist
(``hand_root``) hangs from a free joint ``wrist_free`` (qpos ``[x, y, z, qw, qx, qy, qz]``, table
frame), which IK libraries such as mink integrate on SE(3) without Euler-angle singularities. There is
no table, no object, no gravity and no collision: the model answers "where are the fingertips for
this wrist pose and these joint angles" and gives Jacobians.

Layout of ``qpos`` (nq = 23): ``[0:3]`` wrist position (m), ``[3:7]`` wrist quaternion (w, x, y, z),
``[7:23]`` A_hand (16,) rad in Allegro order. ``qvel`` (nv = 22): ``[0:6]`` wrist twist, ``[6:22]``
joint rates.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import mujoco
import numpy as np

from hardware import allegro
from hardware.geometry import Pose3D
from hardware.models.allegro_hand import DIP_SITES, TIP_SITES, HandModelConfig, add_allegro_hand

WRIST_NQ = 7
WRIST_NV = 6
HAND_QADR = slice(WRIST_NQ, WRIST_NQ + allegro.NUM_JOINTS)
HAND_DADR = slice(WRIST_NV, WRIST_NV + allegro.NUM_JOINTS)


def build_kinematic_hand_spec() -> mujoco.MjSpec:
    """The hand on a free wrist joint, no collisions, no gravity (an uncompiled spec)."""
    spec = mujoco.MjSpec()
    spec.modelname = "allegro_kinematic"
    spec.compiler.degree = False
    spec.option.gravity = [0.0, 0.0, 0.0]
    root = add_allegro_hand(spec, spec.worldbody, HandModelConfig(self_collision=False))
    root.add_freejoint(name="wrist_free")
    for g in spec.geoms:
        g.contype = 0
        g.conaffinity = 0
    return spec


@dataclass
class KinematicHand:
    """Compiled kinematic hand with FK helpers. One instance per thread (it owns an ``MjData``)."""

    model: mujoco.MjModel
    data: mujoco.MjData

    @classmethod
    def build(cls) -> KinematicHand:
        model = build_kinematic_hand_spec().compile()
        return cls(model, mujoco.MjData(model))

    def __post_init__(self) -> None:
        m = self.model
        self.tip_site_ids = np.array([m.site(n).id for n in TIP_SITES])
        self.dip_site_ids = np.array([m.site(n).id for n in DIP_SITES])
        self.root_body_id = m.body("hand_root").id
        jids = [m.joint(n).id for n in allegro.JOINT_NAMES]
        self.joint_ids = np.array(jids)
        if list(m.jnt_qposadr[jids]) != list(range(HAND_QADR.start, HAND_QADR.stop)):
            raise RuntimeError("kinematic hand: unexpected joint layout (hand joints must follow the wrist)")

    @staticmethod
    def qpos_of(wrist: Pose3D, a_hand_rad: np.ndarray) -> np.ndarray:
        """(23,) qpos from a wrist pose and joint angles (16,) rad."""
        return np.concatenate([wrist.position, wrist.quat, np.asarray(a_hand_rad, float)])

    @staticmethod
    def split(qpos: np.ndarray) -> tuple[Pose3D, np.ndarray]:
        """(wrist pose, A_hand (16,)) from a (23,) qpos."""
        q = np.asarray(qpos, float)
        return Pose3D(q[:3].copy(), q[3:7].copy()), q[HAND_QADR].copy()

    def forward(self, qpos: np.ndarray) -> None:
        """Set ``qpos`` and run the kinematics (site and body poses)."""
        self.data.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, self.data)

    def tips(self, qpos: np.ndarray | None = None) -> np.ndarray:
        """P_TIP (4, 3) m for ``qpos`` (default: the current one)."""
        if qpos is not None:
            self.forward(qpos)
        return self.data.site_xpos[self.tip_site_ids].copy()

    def dips(self, qpos: np.ndarray | None = None) -> np.ndarray:
        """P_DIP (4, 3) m."""
        if qpos is not None:
            self.forward(qpos)
        return self.data.site_xpos[self.dip_site_ids].copy()

    def anchors(self, qpos: np.ndarray | None = None) -> np.ndarray:
        """P_hand (16, 3) m: the hand joints' anchor points, as the simulated world measures them."""
        if qpos is not None:
            self.forward(qpos)
        return self.data.xanchor[self.joint_ids].copy()

    def tip_directions(self, qpos: np.ndarray | None = None) -> np.ndarray:
        """Unit d_TIP = (P_TIP - P_DIP) / |.| (4, 3) (eq. 2)."""
        if qpos is not None:
            self.forward(qpos)
        d = self.data.site_xpos[self.tip_site_ids] - self.data.site_xpos[self.dip_site_ids]
        return d / np.linalg.norm(d, axis=1, keepdims=True)


@lru_cache(maxsize=1)
def kinematic_hand() -> KinematicHand:
    """A :class:`KinematicHand` for forward kinematics, one per process (shared by the clearance check, the
    self-collision guard and the label recorder; each poses it before reading)."""
    return KinematicHand.build()


__all__ = ["HAND_DADR", "HAND_QADR", "KinematicHand", "WRIST_NQ", "WRIST_NV", "build_kinematic_hand_spec",
           "kinematic_hand"]

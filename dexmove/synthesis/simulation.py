"""The per-unit MuJoCo world: one object instance alone on the table with the tactile hand.

Thin helpers over :class:`hardware.sim.SimWorld` that the contact, direction and replay stages share:
place object, wrist and fingers at once; which fingertips touch the object; the deepest hand
penetration; hand self-collisions; object tilt. Contact queries read ``MjData.contact`` directly
(no force computation), so they are cheap enough for every control frame.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from hardware.geometry import Pose2D, Pose3D
from hardware.sim import SimWorld, WorldConfig

from .instances import ObjectInstance


class UnitWorld:
    """A :class:`SimWorld` around one :class:`ObjectInstance` (object frame at ``(0, 0, yaw)``)."""

    def __init__(self, instance: ObjectInstance, config: WorldConfig | None = None):
        self.instance = instance
        self.world = SimWorld(instance.scene, config or WorldConfig(), seed=0)
        self.name = instance.obj.name
        w = self.world
        self.obj_geoms = set(int(g) for g in w.object_geom_ids(self.name))
        self.tip_index = {int(g): f for f, g in enumerate(w.tip_geom_ids)}
        self.is_hand = w.is_hand_geom
        self.is_surface = np.zeros(w.model.ngeom, bool)
        self.is_surface[w.surface_geom_ids] = True
        self._state0 = w.get_state()

    # ------------------------------------------------------------------ placing
    def place(self, obj_pose: Pose2D, wrist: Pose3D, a_hand_rad: np.ndarray) -> None:
        """Object at rest at ``obj_pose``, wrist and servo target at ``wrist``, fingers at ``a_hand_rad``
        (positions, setpoints and goals), velocities zero, time zero."""
        w = self.world
        w.set_state(self._state0)
        w.set_object_pose(self.name, obj_pose)
        w.teleport_wrist(wrist)
        w.data.qpos[w.hand_qadr] = a_hand_rad
        w.data.qvel[w.hand_dadr] = 0.0
        w.hold_hand()
        mujoco.mj_forward(w.model, w.data)

    # ------------------------------------------------------------------ queries
    def tip_contacts(self, min_depth_m: float = 0.0) -> np.ndarray:
        """(4,) bool: fingertip f touches the object (penetration >= ``min_depth_m``)."""
        d = self.world.data
        out = np.zeros(4, bool)
        n = d.ncon
        if n == 0:
            return out
        geoms = d.contact.geom[:n]
        dist = d.contact.dist[:n]
        for (g1, g2), dd in zip(geoms, dist, strict=True):
            if -dd < min_depth_m:
                continue
            if g1 in self.obj_geoms and g2 in self.tip_index:
                out[self.tip_index[g2]] = True
            elif g2 in self.obj_geoms and g1 in self.tip_index:
                out[self.tip_index[g1]] = True
        return out

    def hand_penetration(self) -> tuple[float, float]:
        """Deepest (hand-object or hand-surface, hand-hand) penetration (m, >= 0)."""
        d = self.world.data
        n = d.ncon
        worst_env, worst_self = 0.0, 0.0
        if n == 0:
            return worst_env, worst_self
        geoms = d.contact.geom[:n]
        dist = d.contact.dist[:n]
        h1, h2 = self.is_hand[geoms[:, 0]], self.is_hand[geoms[:, 1]]
        pen = -dist
        self_mask = h1 & h2
        env_mask = h1 ^ h2
        if self_mask.any():
            worst_self = float(max(0.0, pen[self_mask].max()))
        if env_mask.any():
            worst_env = float(max(0.0, pen[env_mask].max()))
        return worst_env, worst_self

    def self_collision(self, min_penetration_m: float = 1e-4) -> bool:
        return self.hand_penetration()[1] >= min_penetration_m

    def object_pose(self) -> tuple[np.ndarray, float, float]:
        """(position (3,) m, yaw rad, tilt rad: angle of the object's z axis from vertical)."""
        p = self.world.object_pose(self.name)
        R = p.rotation
        tilt = math.acos(float(np.clip(R[2, 2], -1.0, 1.0)))
        return p.position, float(math.atan2(R[1, 0], R[0, 0])), tilt

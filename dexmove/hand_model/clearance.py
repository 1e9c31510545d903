"""Is a contact hand pose collision free? The hand's geometry against the perceived object cloud.

The contact policy proposes K hand poses (Sec. 4.1, Appx. A.3.2: "keep the feasible one - reachable and
collision free"). A pose whose palm or finger links overlap the object knocks it while the hand comes
down (a tall can topples before the push starts); a fingertip may press in a little (that is the
contact). :class:`HandClearance` places the hand's collision geometry (the simulator's hand model,
:mod:`.kinematics`: boxes, capsules, the flange cylinder) at a candidate pose by forward
kinematics and returns how deep the object's points go into the links and into the fingertips.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import mujoco
import numpy as np

from hardware.models.allegro_hand import TIP_GEOMS
from hardware.models.tree import body_descendants

from .kinematics import kinematic_hand


@dataclass(frozen=True)
class Penetration:
    """Deepest penetration (m, >= 0) of the object's points into the hand's link geoms and fingertips, and
    how far the lowest link (palm, flange, finger links; not the fingertips) reaches below the table top
    plus ``table_margin_m`` (0: clear)."""

    links_m: float
    tips_m: float
    table_m: float = 0.0


class HandClearance:
    """Signed distances from object points to the hand's geoms at a wrist pose and joint angles."""

    def __init__(self) -> None:
        self.hand = kinematic_hand()  # shared; posed by every call before it is read
        m = self.hand.model
        hand_bodies = body_descendants(m, self.hand.root_body_id)  # all the hand's geoms hang below hand_root
        geoms = [g for g in range(m.ngeom) if int(m.geom_bodyid[g]) in hand_bodies]
        self.geoms = np.array(geoms)
        tip_ids = {m.geom(n).id for n in TIP_GEOMS}
        self.is_tip = np.array([g in tip_ids for g in geoms])

    def penetration(self, qpos: np.ndarray, cloud_m: np.ndarray, table_margin_m: float = 0.0,
                    margin_m: float = 0.0) -> Penetration:
        """``qpos`` (23,) wrist position, quaternion (w, x, y, z), A_hand; ``cloud_m`` (N, 3) table frame
        (the table top is z = 0). With ``margin_m`` the geoms are grown by that much (m): a point that
        close to a link counts as ``margin_m - distance`` deep."""
        self.hand.forward(qpos)
        d = self.hand.data
        m = self.hand.model
        pts = _near_hand(np.asarray(cloud_m, float), d.geom_xpos[self.geoms], m.geom_rbound[self.geoms], margin_m)
        depth = np.zeros(len(self.geoms))
        for k, g in enumerate(self.geoms if len(pts) else ()):
            local = (pts - d.geom_xpos[g]) @ d.geom_xmat[g].reshape(3, 3)
            sdf = _sdf(int(m.geom_type[g]), m.geom_size[g], local)
            depth[k] = max(0.0, margin_m - float(sdf.min()))
        low = min(_lowest_z(int(m.geom_type[g]), m.geom_size[g], d.geom_xpos[g], d.geom_xmat[g].reshape(3, 3))
                  for g in self.geoms[~self.is_tip])
        return Penetration(float(depth[~self.is_tip].max(initial=0.0)), float(depth[self.is_tip].max(initial=0.0)),
                           max(0.0, table_margin_m - low))


def _near_hand(pts: np.ndarray, centres: np.ndarray, rbound: np.ndarray, margin_m: float) -> np.ndarray:
    """The points (N, 3) that can count as inside a geom grown by ``margin_m``: within ``margin_m`` of the
    sphere around the geoms' bounding spheres (``centres`` (G, 3), radii ``rbound`` (G,)). A point farther
    out is farther than ``margin_m`` from every geom (each lies inside its bounding sphere), so dropping it
    changes no depth; most of a desk's neighbour points are (the hand spans about 30 cm)."""
    c = centres.mean(axis=0)
    reach = float(np.max(np.linalg.norm(centres - c, axis=1) + rbound)) + margin_m
    return pts[np.einsum("ij,ij->i", pts - c, pts - c) < reach * reach] if reach > 0 else pts[:0]


def _lowest_z(kind: int, size: np.ndarray, pos: np.ndarray, R: np.ndarray) -> float:
    """Lowest world z (m) of a box, capsule, cylinder or sphere at ``pos`` with rotation ``R``."""
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return float(pos[2] - np.abs(R[2, :]) @ size[:3])
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return float(pos[2] - abs(R[2, 2]) * size[1] - size[0])
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return float(pos[2] - abs(R[2, 2]) * size[1] - size[0] * np.hypot(R[2, 0], R[2, 1]))
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return float(pos[2] - size[0])
    raise ValueError(f"hand geom type {kind} has no extent function here")


def _sdf(kind: int, size: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Signed distance (N,) of points ``p`` (N, 3), in the geom's frame, to a box, capsule, cylinder or sphere."""
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        q = np.abs(p) - size[:3]
        return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        z = np.clip(p[:, 2], -size[1], size[1])
        return np.linalg.norm(p - np.column_stack([np.zeros_like(z), np.zeros_like(z), z]), axis=1) - size[0]
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        q = np.column_stack([np.linalg.norm(p[:, :2], axis=1) - size[0], np.abs(p[:, 2]) - size[1]])
        return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return np.linalg.norm(p, axis=1) - size[0]
    raise ValueError(f"hand geom type {kind} has no distance function here")


@lru_cache(maxsize=1)
def hand_clearance() -> HandClearance:
    """One model per process (building it compiles a MuJoCo model)."""
    return HandClearance()


__all__ = ["HandClearance", "Penetration", "hand_clearance"]

"""Where the skill's object point cloud comes from.

As the rig's :data:`~hardware.rig.Perception` says: ``camera`` (always on hardware, the default in sim) -
the multi-view fusion of :mod:`dexmove.perception` (masks, shape-from-silhouette, voxel grid, outlier
removal, fixed N) on the rig's depth cameras; ``model`` (a privileged simulation option) - points sampled
on the scene model of the object placed at its *tracked* pose, what a perfect camera would give.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dexmove.data.schema import POINT_CLOUD_SIZE
from hardware.errors import ConfigError
from hardware.geometry import Pose2D
from hardware.rig import Rig
from hardware.scene.surface import ObjectGeometry

from .observation import Observation
from .tipping import TipModel


def object_cloud(rig: Rig, name: str, obs: Observation, seed: int = 0,
                 num_points: int = POINT_CLOUD_SIZE) -> np.ndarray:
    """(num_points, 3) float32 object points in the table frame (m)."""
    if rig.perception == "camera":
        if not rig.cameras:
            raise ConfigError("camera perception: the rig has no depth cameras to perceive the object with")
        from dexmove.perception import ObjectCloudConfig, perceive_object  # lazy: open3d, only with cameras

        return perceive_object(rig, name, config=ObjectCloudConfig(num_points=num_points, seed=seed)).points
    if rig.scene is None:
        raise ConfigError("model perception needs the rig's scene model: cannot perceive the object")
    return _model_points(rig.scene.object(name), obs.obj_pose2d, np.random.default_rng([seed, 7]), num_points)


def _model_points(obj, pose: Pose2D, rng: np.random.Generator, n: int) -> np.ndarray:
    """(n, 3) float32 points on the scene model ``obj`` standing upright at ``pose`` (table frame, m)."""
    local = ObjectGeometry.of(obj).sample_surface(rng, n)
    xy = Pose2D(pose.x, pose.y, pose.yaw).transform_points(local[:, :2])
    return np.column_stack([xy, local[:, 2] + obj.rest_height()]).astype(np.float32)


def hand_touches(qpos: np.ndarray, points: np.ndarray, margin_m: float) -> bool:
    """Whether the hand at ``qpos`` (23,) - wrist position, quaternion, 16 joint angles - comes within
    ``margin_m`` (m) of any of ``points`` (M, 3), with a link or a fingertip."""
    from dexmove.hand_model import hand_clearance  # lazy: the hand's kinematic model, MuJoCo

    pen = hand_clearance().penetration(qpos, points, margin_m=margin_m)
    return pen.links_m > 0.0 or pen.tips_m > 0.0


SWEEP_STEP_M = 0.01
"""Spacing (m) of the copies :meth:`Neighbours.swept_down` makes of a fragile point: under the margins the
hand keeps (3 mm) plus its links' radii (about 1 cm), no pose between two copies goes unseen."""


@dataclass(frozen=True)
class Neighbours:
    """The other objects around the one being moved, as points (table frame, m)."""

    points: np.ndarray
    """(M, 3) float32 points on the other objects' scene models, each at its tracked pose."""
    fragile: np.ndarray
    """(M,) bool: the points high enough on their object that a push there could tip it over (above its
    :meth:`~skills.tipping.TipModel.tip_height_m`: the upper part of a can, say)."""
    owner: np.ndarray | None = None
    """(M,) int: which of :attr:`names` each point lies on (None: not known)."""
    names: tuple[str, ...] = ()
    """The objects the points lie on."""

    def crowded_by(self, qpos: np.ndarray, margin_m: float) -> tuple[str, ...]:
        """The objects whose :attr:`fragile` points the hand at ``qpos`` (23,) - wrist position, quaternion,
        16 joint angles - comes within ``margin_m`` of (links or fingertips), where a touch could tip them over;
        by name when the owners are known, else ``("a neighbour",)``; empty when it keeps clear of them all."""
        def touches(mask: np.ndarray) -> bool:
            return bool(np.any(mask)) and hand_touches(qpos, self.points[mask], margin_m)

        if not touches(self.fragile):
            return ()
        if self.owner is None:
            return ("a neighbour",)
        return tuple(n for i, n in enumerate(self.names) if touches(self.fragile & (self.owner == i)))

    def swept_down(self, step_m: float = SWEEP_STEP_M) -> Neighbours:
        """These neighbours with every :attr:`fragile` point repeated every ``step_m`` (m) straight down to the
        table: a hand that comes down vertically onto a pose touches those copies at that pose exactly when
        it passes the point on its way. A finger that ends beside a can's lower half (harmless) went past its
        upper half coming down (traced: random desk 11, a 12 cm can tipped 20 deg by the index fingertip on the
        way down to a contact that touched only its lower half)."""
        z = self.points[self.fragile, 2].astype(float)
        steps = np.floor(np.maximum(z, 0.0) / step_m).astype(int)
        if not len(z) or not steps.any():
            return self
        src = np.repeat(np.flatnonzero(self.fragile), steps)
        k = np.concatenate([np.arange(1, n + 1) for n in steps if n])
        copies = self.points[src].copy()
        copies[:, 2] -= (k * step_m).astype(copies.dtype)
        owner = None if self.owner is None else np.concatenate([self.owner, self.owner[src]])
        return Neighbours(np.concatenate([self.points, copies]), np.concatenate([self.fragile, np.ones(len(src), bool)]),
                          owner, self.names)


def neighbours(rig: Rig, name: str, seed: int = 0, points_per_object: int = 200) -> Neighbours:
    """The *other* objects of the rig's scene model than ``name``, each placed at its tracked pose (an
    object the tracker has lost at its last pose, the best guess of where it still is): what the hand must
    keep clear of while it works on ``name``. Empty without a scene model or other tracked objects."""
    if rig.scene is None:
        return Neighbours(np.zeros((0, 3), np.float32), np.zeros(0, bool))
    frame = rig.tracker.read()
    rng = np.random.default_rng([seed, 11])
    points, fragile, owner, names = [], [], [], []
    for obj in rig.scene.objects:
        if obj.name == name or obj.name not in frame.objects:
            continue
        pts = _model_points(obj, frame.objects[obj.name].pose2d, rng, points_per_object)
        points.append(pts)
        fragile.append(pts[:, 2] > TipModel(obj, 0.0).tip_height_m())
        owner.append(np.full(len(pts), len(names)))
        names.append(obj.name)
    if not points:
        return Neighbours(np.zeros((0, 3), np.float32), np.zeros(0, bool))
    return Neighbours(np.concatenate(points), np.concatenate(fragile), np.concatenate(owner), tuple(names))


def neighbour_cloud(rig: Rig, name: str, seed: int = 0, points_per_object: int = 200) -> np.ndarray:
    """(M, 3) float32 points of :func:`neighbours` (``(0, 3)`` when there are none)."""
    return neighbours(rig, name, seed, points_per_object).points

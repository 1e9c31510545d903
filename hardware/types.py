"""Timestamped observation and command types exchanged through the hardware interfaces.

Every observation carries ``stamp_s``: the time (s) at which it was measured, on the device's clock
(``time.monotonic()`` for real devices, simulated time for the simulator). Arrays are float64 unless
stated; shapes are given in each field's comment.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import RegistryError
from .geometry import Pose2D, Pose3D

__all__ = [
    "ArmState",
    "HandState",
    "TactileReading",
    "TactileFrame",
    "CameraIntrinsics",
    "DepthFrame",
    "TrackedObject",
    "TrackerFrame",
]


@dataclass(frozen=True)
class ArmState:
    """Measured wrist (end-effector) state in the table frame.

    ``wrist_pose``: (R_wrist, T_wrist) of the paper; ``target_pose``: the pose the controller is
    currently driving to (after clipping); ``moving``: the controller has not yet reached it.
    """

    stamp_s: float
    wrist_pose: Pose3D
    target_pose: Pose3D
    linear_velocity_m_s: np.ndarray  # (3,)
    angular_velocity_rad_s: np.ndarray  # (3,)
    moving: bool


@dataclass(frozen=True)
class HandState:
    """Measured hand state. ``positions_rad``: A_hand (16,), real Allegro order."""

    stamp_s: float
    positions_rad: np.ndarray  # (16,)
    velocities_rad_s: np.ndarray  # (16,)
    targets_rad: np.ndarray  # (16,) the targets being tracked (after clipping)
    efforts: np.ndarray  # (16,) actuator effort (N m in sim; normalised PWM on hardware)
    joint_positions_m: np.ndarray | None = None  # (16, 3) P_hand: joint origins, table frame, if known


@dataclass(frozen=True)
class TactileReading:
    """One finger's tactile observation.

    ``field``: the tactile vector field V (33, 4). Channels, each normalised to [-1, 1]:
      0, 1  shear direction (unit vector in the marker's tangent basis; 0, 0 when no shear),
      2     shear magnitude / ``TactileScales.shear_scale`` clipped to [0, 1],
      3     normal (indentation) / ``TactileScales.depth_scale_m`` clipped to [0, 1].
    ``depth_m``: indentation depth D_sensor (m), the paper's normal-force surrogate G (eq. 4).
    ``normal_force_n``: estimated normal force (N) where the sensor can tell, else NaN.
    ``contact_point``: C, contact position in the fingertip's local frame (3,), NaN without contact.
    ``marker_valid``: (33,) False for markers that are occluded/untracked (never invented).
    """

    field: np.ndarray  # (33, 4)
    depth_m: float
    normal_force_n: float
    in_contact: bool
    contact_point: np.ndarray  # (3,)
    marker_valid: np.ndarray  # (33,) bool


@dataclass(frozen=True)
class TactileFrame:
    """All four fingers at one instant, finger order index, middle, ring, thumb."""

    stamp_s: float
    fingers: tuple[TactileReading, ...]

    @property
    def field(self) -> np.ndarray:
        """V for all fingers, (F=4, 33, 4)."""
        return np.stack([f.field for f in self.fingers])

    @property
    def depth_m(self) -> np.ndarray:
        """G per finger (indentation depth, m), (4,)."""
        return np.array([f.depth_m for f in self.fingers])

    @property
    def contact_points(self) -> np.ndarray:
        """C, (4, 3) in fingertip frames; NaN rows without contact."""
        return np.stack([f.contact_point for f in self.fingers])

    @property
    def in_contact(self) -> np.ndarray:
        return np.array([f.in_contact for f in self.fingers])


PixelBox = tuple[int, int, int, int]
"""A region of an image, ``(u0, v0, u1, v1)`` pixels (u right, v down; ``u1``, ``v1`` exclusive)."""

NO_PIXELS: PixelBox = (0, 0, 1, 1)
"""The box to read when nothing of an image is needed (a capture still needs one pixel)."""


def clip_box(box: PixelBox, width: int, height: int) -> PixelBox:
    """``box`` inside a ``width`` x ``height`` image; :data:`NO_PIXELS` where nothing of it is inside."""
    u0, v0 = max(int(box[0]), 0), max(int(box[1]), 0)
    u1, v1 = min(int(box[2]), width), min(int(box[3]), height)
    return (u0, v0, u1, v1) if u0 < u1 and v0 < v1 else NO_PIXELS


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics (pixels), OpenCV convention: x right, y down, z forward."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    distortion: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)

    @property
    def K(self) -> np.ndarray:
        """Camera matrix (3, 3)."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class DepthFrame:
    """One RGB-D capture.

    ``color``: (H, W, 3) uint8 RGB. ``depth_m``: (H, W) float32 metres along the optical axis, 0 where
    invalid. ``segmentation``: (H, W) int32 object ids (0 background, ``k`` = ``labels[k]``) or None
    where the device cannot segment. ``camera_pose``: T_table_camera (OpenCV optical frame).
    """

    stamp_s: float
    color: np.ndarray
    depth_m: np.ndarray
    intrinsics: CameraIntrinsics
    camera_pose: Pose3D
    segmentation: np.ndarray | None = None
    labels: dict[int, str] = field(default_factory=dict)

    def deproject(self, u: np.ndarray, v: np.ndarray, depth_m: np.ndarray | None = None) -> np.ndarray:
        """Pixels (u right, v down) with depth -> points (N, 3) in the table frame."""
        u = np.asarray(u, dtype=float).ravel()
        v = np.asarray(v, dtype=float).ravel()
        z = (self.depth_m[v.astype(int), u.astype(int)] if depth_m is None else np.asarray(depth_m)).ravel()
        k = self.intrinsics
        pts_cam = np.stack([(u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z], axis=1)
        return self.camera_pose.transform_points(pts_cam)

    def point_cloud(self, mask: np.ndarray | None = None, stride: int = 1) -> np.ndarray:
        """All valid depth pixels (optionally masked) as points (N, 3) in the table frame."""
        h, w = self.depth_m.shape
        vv, uu = np.mgrid[0:h:stride, 0:w:stride]
        d = self.depth_m[::stride, ::stride]
        ok = d > 0
        if mask is not None:
            ok &= mask[::stride, ::stride].astype(bool)
        return self.deproject(uu[ok], vv[ok], d[ok])


@dataclass(frozen=True)
class TrackedObject:
    """Tracked pose of one object; ``lost`` means the pose is the last known one, not a new measurement."""

    name: str
    pose: Pose3D  # full 6-D pose, table frame
    lost: bool
    last_seen_s: float

    @property
    def pose2d(self) -> Pose2D:
        """(x, y, yaw) on the table."""
        return self.pose.to_pose2d()


@dataclass(frozen=True)
class TrackerFrame:
    stamp_s: float
    objects: dict[str, TrackedObject]

    def __getitem__(self, name: str) -> TrackedObject:
        try:
            return self.objects[name]
        except KeyError:

            raise RegistryError(
                f"object {name!r} is not tracked; tracked objects: {sorted(self.objects)}"
            ) from None

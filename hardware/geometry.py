"""Pose and frame types with SE(2)/SE(3) helpers.

Conventions (used everywhere in DexMove):

* The **table frame** has its origin at the centre of the table top, x away from the robot, y to the
  robot's left, z up. Yaw is counter-clockwise seen from above.
* Lengths are metres and angles radians in code. Files written by people use degrees (scene files);
  they are converted once, at the boundary.
* Quaternions are ``(w, x, y, z)`` (MuJoCo's order), unit norm.
* ``T_a_b`` is the pose of frame *b* expressed in frame *a* (maps points in *b* to *a*).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "Pose2D",
    "Pose3D",
    "wrap_angle",
    "quat_to_mat",
    "mat_to_quat",
    "quat_mul",
    "quat_conj",
    "axis_angle_to_quat",
    "quat_to_axis_angle",
    "rot_z",
    "yaw_of_mat",
    "mat_to_rot6d",
    "rot6d_to_mat",
]


def wrap_angle(a: float | np.ndarray) -> float | np.ndarray:
    """An angle (rad) wrapped to [-pi, pi] as ``atan2(sin a, cos a)`` (element-wise for arrays): the one
    angle wrap of the project."""
    if isinstance(a, np.ndarray):
        return np.arctan2(np.sin(a), np.cos(a))
    return math.atan2(math.sin(a), math.cos(a))


def rot_z(yaw: float) -> np.ndarray:
    """Rotation matrix (3, 3) about +z by ``yaw`` radians."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def quat_to_mat(q: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) -> rotation matrix (3, 3)."""
    w, x, y, z = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def mat_to_quat(R: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) -> unit quaternion (w, x, y, z) with w >= 0."""
    R = np.asarray(R, dtype=float)
    t = np.trace(R)
    if t > 0:
        s = math.sqrt(t + 1.0) * 2
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2]) * 2
        q = [(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif R[1, 1] > R[2, 2]:
        s = math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2]) * 2
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s]
    else:
        s = math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1]) * 2
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s]
    q = np.array(q)
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a * b of quaternions (w, x, y, z)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def quat_conj(q: np.ndarray) -> np.ndarray:
    """Conjugate (inverse for unit quaternions)."""
    return np.array([q[0], -q[1], -q[2], -q[3]], dtype=float)


def axis_angle_to_quat(rotvec: np.ndarray) -> np.ndarray:
    """Rotation vector (3,) (axis * angle, rad) -> quaternion (w, x, y, z)."""
    rotvec = np.asarray(rotvec, dtype=float)
    angle = float(np.linalg.norm(rotvec))
    if angle < 1e-12:
        return np.array([1.0, 0.0, 0.0, 0.0])
    axis = rotvec / angle
    return np.concatenate([[math.cos(angle / 2)], axis * math.sin(angle / 2)])


def quat_to_axis_angle(q: np.ndarray) -> np.ndarray:
    """Quaternion (w, x, y, z) -> rotation vector (3,) with angle in [0, pi]."""
    q = np.asarray(q, dtype=float) / np.linalg.norm(q)
    if q[0] < 0:
        q = -q
    s = float(np.linalg.norm(q[1:]))
    if s < 1e-12:
        return np.zeros(3)
    angle = 2.0 * math.atan2(s, q[0])
    return q[1:] / s * angle


def yaw_of_mat(R: np.ndarray) -> float:
    """Yaw (rad) of a rotation: the heading of its x axis projected on the table plane."""
    return math.atan2(R[1, 0], R[0, 0])


def mat_to_rot6d(R: np.ndarray) -> np.ndarray:
    """Continuous 6-D rotation representation (Zhou et al. 2019): the first two columns, (6,)."""
    R = np.asarray(R, dtype=float)
    return np.concatenate([R[:, 0], R[:, 1]])


def rot6d_to_mat(r6: np.ndarray) -> np.ndarray:
    """Inverse of :func:`mat_to_rot6d` by Gram-Schmidt; accepts any non-degenerate (6,) input."""
    a, b = np.asarray(r6[:3], dtype=float), np.asarray(r6[3:6], dtype=float)
    x = a / np.linalg.norm(a)
    b = b - x * float(x @ b)
    y = b / np.linalg.norm(b)
    return np.stack([x, y, np.cross(x, y)], axis=1)


@dataclass(frozen=True)
class Pose2D:
    """Planar pose on the table: position (m) and yaw (rad), table frame."""

    x: float
    y: float
    yaw: float

    @classmethod
    def from_degrees(cls, x: float, y: float, yaw_deg: float) -> Pose2D:
        return cls(float(x), float(y), math.radians(yaw_deg))

    @property
    def xy(self) -> np.ndarray:
        return np.array([self.x, self.y])

    def as_array(self) -> np.ndarray:
        """(3,) array ``[x, y, yaw]``."""
        return np.array([self.x, self.y, self.yaw])

    def matrix(self) -> np.ndarray:
        """Homogeneous 2-D transform (3, 3)."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([[c, -s, self.x], [s, c, self.y], [0.0, 0.0, 1.0]])

    def compose(self, other: Pose2D) -> Pose2D:
        """``self * other``: ``other`` expressed in this pose's frame, mapped to the parent frame."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return Pose2D(
            self.x + c * other.x - s * other.y,
            self.y + s * other.x + c * other.y,
            float(wrap_angle(self.yaw + other.yaw)),
        )

    def inverse(self) -> Pose2D:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return Pose2D(-(c * self.x + s * self.y), -(-s * self.x + c * self.y), float(wrap_angle(-self.yaw)))

    def transform_points(self, pts: np.ndarray) -> np.ndarray:
        """Map points (N, 2) from this pose's frame to the parent frame."""
        pts = np.atleast_2d(pts)
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        R = np.array([[c, -s], [s, c]])
        return pts @ R.T + self.xy

    def distance_to(self, other: Pose2D) -> float:
        """Euclidean distance (m) between positions."""
        return float(math.hypot(self.x - other.x, self.y - other.y))

    def yaw_error_to(self, other: Pose2D) -> float:
        """Signed smallest yaw difference ``other.yaw - self.yaw`` (rad) in [-pi, pi]."""
        return float(wrap_angle(other.yaw - self.yaw))

    def interpolate(self, other: Pose2D, f: float) -> Pose2D:
        """The pose a fraction ``f`` of the way to ``other``: straight line, the shorter way round in yaw."""
        return Pose2D(self.x + f * (other.x - self.x), self.y + f * (other.y - self.y),
                      float(wrap_angle(self.yaw + f * self.yaw_error_to(other))))

    def to_pose3d(self, z: float = 0.0) -> Pose3D:
        return Pose3D(np.array([self.x, self.y, z]), axis_angle_to_quat([0.0, 0.0, self.yaw]))


@dataclass(frozen=True)
class Pose3D:
    """Rigid pose: position (3,) in metres and unit quaternion (w, x, y, z)."""

    position: np.ndarray
    quat: np.ndarray

    def __post_init__(self) -> None:
        p = np.asarray(self.position, dtype=float).reshape(3)
        q = np.asarray(self.quat, dtype=float).reshape(4)
        n = np.linalg.norm(q)
        if not np.isfinite(n) or n < 1e-9:
            raise ValueError(f"Pose3D quaternion must be non-zero and finite, got {q.tolist()}")
        object.__setattr__(self, "position", p)
        object.__setattr__(self, "quat", q / n)

    @classmethod
    def identity(cls) -> Pose3D:
        return cls(np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))

    @classmethod
    def from_matrix(cls, T: np.ndarray) -> Pose3D:
        """From a homogeneous transform (4, 4)."""
        T = np.asarray(T, dtype=float)
        return cls(T[:3, 3].copy(), mat_to_quat(T[:3, :3]))

    @classmethod
    def from_rotation(cls, R: np.ndarray, position: np.ndarray) -> Pose3D:
        return cls(np.asarray(position, dtype=float), mat_to_quat(R))

    @property
    def rotation(self) -> np.ndarray:
        """Rotation matrix (3, 3)."""
        return quat_to_mat(self.quat)

    def matrix(self) -> np.ndarray:
        """Homogeneous transform (4, 4)."""
        T = np.eye(4)
        T[:3, :3] = self.rotation
        T[:3, 3] = self.position
        return T

    def compose(self, other: Pose3D) -> Pose3D:
        """``self * other``."""
        return Pose3D(self.position + self.rotation @ other.position, quat_mul(self.quat, other.quat))

    def inverse(self) -> Pose3D:
        Rt = self.rotation.T
        return Pose3D(-Rt @ self.position, quat_conj(self.quat))

    def transform_points(self, pts: np.ndarray) -> np.ndarray:
        """Map points (N, 3) from this frame into the parent frame."""
        pts = np.atleast_2d(np.asarray(pts, dtype=float))
        return pts @ self.rotation.T + self.position

    @property
    def yaw(self) -> float:
        """Heading (rad) of the frame's x axis on the table plane."""
        return yaw_of_mat(self.rotation)

    @property
    def tilt(self) -> float:
        """Angle (rad) of the frame's z axis from the vertical: 0 upright, pi/2 lying on its side."""
        return math.acos(max(-1.0, min(1.0, float(self.rotation[2, 2]))))

    def to_pose2d(self) -> Pose2D:
        return Pose2D(float(self.position[0]), float(self.position[1]), self.yaw)

    def rotation_angle_to(self, other: Pose3D) -> float:
        """Geodesic angle (rad) between the two orientations."""
        d = abs(float(np.dot(self.quat, other.quat)))
        return 2.0 * math.acos(min(1.0, d))

    def as_array(self) -> np.ndarray:
        """(7,) ``[x, y, z, qw, qx, qy, qz]``."""
        return np.concatenate([self.position, self.quat])

    def __eq__(self, other: object) -> bool:  # numpy fields: compare by value
        if not isinstance(other, Pose3D):
            return NotImplemented
        return bool(np.allclose(self.position, other.position) and
                    abs(abs(float(np.dot(self.quat, other.quat))) - 1.0) < 1e-9)

    def __hash__(self) -> int:
        return hash((tuple(np.round(self.position, 9)), tuple(np.round(self.quat, 9))))

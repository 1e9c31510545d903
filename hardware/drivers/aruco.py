"""Object tracking from ArUco markers (paper Appx. A.4), with OpenCV's current API.

Each object carries several square markers; for each the configuration stores its id, the side of its
black square ``size_m`` and its pose in the object frame, T_object_marker (marker frame: origin at the
square's centre, x right and y up on the printed marker, z out of the face; OpenCV's corner order
TL, TR, BR, BL = (-L/2, L/2), (L/2, L/2), (L/2, -L/2), (-L/2, -L/2)).

Per camera image: ``cv2.aruco.ArucoDetector.detectMarkers`` finds the markers, ``cv2.solvePnPGeneric``
with ``SOLVEPNP_IPPE_SQUARE`` gives both planar-square solutions T_camera_marker, and the object pose is

    T_table_object = T_table_camera  T_camera_marker  (T_object_marker)^-1

for every visible marker, so any one marker is enough. Of the two IPPE solutions the one with the lower
reprojection error wins; with ``planar`` (objects rest on the table, the DexMove case) the one that keeps
the object upright wins, and the reported pose is (x, y, z, yaw) with roll = pitch = 0. Several
estimates (markers, cameras) are averaged weighted by the markers' image areas. An object seen in no
camera is reported ``lost`` with its last pose.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import cv2
import numpy as np

from ..errors import ConfigError
from ..geometry import Pose3D, axis_angle_to_quat, mat_to_quat
from ..interfaces import Clock, DepthCamera, ObjectTracker
from ..types import TrackedObject, TrackerFrame


def aruco_dictionaries() -> list[str]:
    """Names of OpenCV's predefined dictionaries (``DICT_4X4_50`` ...)."""
    return sorted(n for n in dir(cv2.aruco) if n.startswith("DICT_"))


def dictionary_size(name: str) -> int:
    """How many marker ids the predefined dictionary ``name`` has (ids are 0 .. size - 1)."""
    return int(get_dictionary(name).bytesList.shape[0])


def get_dictionary(name: str):
    if name not in aruco_dictionaries():
        raise ConfigError(f"unknown ArUco dictionary {name!r}; known: {', '.join(aruco_dictionaries())}")
    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name))


@dataclass(frozen=True)
class MarkerSpec:
    """One marker on an object: id, side of the black square (m), T_object_marker."""

    marker_id: int
    size_m: float
    pose_in_object: Pose3D = field(default_factory=Pose3D.identity)

    def corners_m(self) -> np.ndarray:
        """(4, 3) corner coordinates in the marker frame, OpenCV's order."""
        h = self.size_m / 2
        return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])


@dataclass(frozen=True)
class ArucoTrackerConfig:
    objects: dict[str, tuple[MarkerSpec, ...]]
    dictionary: str = "DICT_4X4_50"
    planar: bool = True
    rest_heights_m: dict[str, float] = field(default_factory=dict)
    """Height (m) of each object's origin above the table when it rests upright. With ``planar``, a known
    height pins each marker centre to its plane: the position comes from where the camera ray through the
    marker's centre meets that plane, which removes PnP's depth error (the largest one for small markers)."""
    stale_after_s: float = 0.2
    min_marker_px: float = 10.0
    """Detections whose shortest side is below this (px) are ignored (too small for a reliable pose)."""

    def __post_init__(self) -> None:
        seen: dict[int, str] = {}
        for obj, markers in self.objects.items():
            for m in markers:
                if m.marker_id in seen:
                    raise ConfigError(f"ArUco marker id {m.marker_id} is used by both {seen[m.marker_id]!r} and "
                                      f"{obj!r}; every id must be unique")
                if not m.size_m > 0:
                    raise ConfigError(f"ArUco marker {m.marker_id} of {obj!r}: size_m must be > 0, got {m.size_m}")
                seen[m.marker_id] = obj


@dataclass(frozen=True)
class MarkerObservation:
    """One detected marker of a known object: its pose estimate and weight (image area, px^2)."""

    object_name: str
    marker_id: int
    camera: str
    object_pose: Pose3D  # T_table_object from this marker
    marker_pose_camera: Pose3D  # T_camera_marker
    area_px: float
    reprojection_px: float


def _pose_from_rvec(rvec: np.ndarray, tvec: np.ndarray) -> Pose3D:
    R, _ = cv2.Rodrigues(np.asarray(rvec, float).reshape(3, 1))
    return Pose3D(np.asarray(tvec, float).reshape(3), mat_to_quat(R))


class ArucoTracker(ObjectTracker):
    """The :class:`ObjectTracker` of the real rig: ArUco markers seen by one or more calibrated cameras."""

    def __init__(self, cameras: list[DepthCamera], config: ArucoTrackerConfig, name: str = "aruco",
                 clock: Clock | None = None):
        super().__init__(name, config.stale_after_s)
        if not cameras:
            raise ConfigError(f"ArUco tracker {name!r} needs at least one camera")
        self.cameras, self.config, self.clock = list(cameras), config, clock
        self._detector = cv2.aruco.ArucoDetector(get_dictionary(config.dictionary), self._parameters())
        self._owner = {m.marker_id: (obj, m) for obj, ms in config.objects.items() for m in ms}
        self._last: dict[str, TrackedObject] = {}

    @staticmethod
    def _parameters():
        p = cv2.aruco.DetectorParameters()
        p.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        return p

    @property
    def object_names(self) -> tuple[str, ...]:
        return tuple(self.config.objects)

    @property
    def viewpoints_m(self) -> np.ndarray:
        """The cameras' positions (K, 3), table frame."""
        return np.array([c.camera_pose.position for c in self.cameras]).reshape(-1, 3)

    def _now(self) -> float:
        return self.clock.now() if self.clock is not None else time.monotonic()

    def _connect(self) -> None:
        for cam in self.cameras:
            cam.connect()
        self._last = {}

    def _close(self) -> None:
        for cam in self.cameras:
            cam.close()

    # ------------------------------------------------------------------ detection
    def detect(self, image_rgb: np.ndarray, camera: DepthCamera) -> list[MarkerObservation]:
        """Known markers in one RGB image of ``camera``, each with the object pose it implies."""
        gray = cv2.cvtColor(image_rgb, cv2.COLOR_RGB2GRAY) if image_rgb.ndim == 3 else image_rgb
        corners, ids, _ = self._detector.detectMarkers(gray)
        if ids is None:
            return []
        k = camera.intrinsics
        K, dist = k.K, np.asarray(k.distortion, float)
        T_table_cam = camera.camera_pose
        out = []
        for c, mid in zip(corners, ids.ravel(), strict=True):
            if int(mid) not in self._owner:
                continue
            obj, spec = self._owner[int(mid)]
            img = c.reshape(4, 2).astype(np.float64)
            sides = np.linalg.norm(img - np.roll(img, 1, axis=0), axis=1)
            if sides.min() < self.config.min_marker_px:
                continue
            n, rvecs, tvecs, errs = cv2.solvePnPGeneric(spec.corners_m(), img, K, dist,
                                                        flags=cv2.SOLVEPNP_IPPE_SQUARE)
            cands = []
            for i in range(n):
                if not (np.all(np.isfinite(rvecs[i])) and np.all(np.isfinite(tvecs[i]))):
                    continue  # a degenerate square (grazing or tiny): PnP gives NaN, no pose
                T_cam_marker = _pose_from_rvec(rvecs[i], tvecs[i])
                T_obj = T_table_cam.compose(T_cam_marker).compose(spec.pose_in_object.inverse())
                tilt = math.acos(min(1.0, max(-1.0, float(T_obj.rotation[2, 2]))))
                cands.append((tilt if self.config.planar else float(np.ravel(errs)[i]), float(np.ravel(errs)[i]), T_obj, T_cam_marker))
            if not cands:
                continue
            _, err, T_obj, T_cam_marker = min(cands, key=lambda t: t[0])
            if self.config.planar and obj in self.config.rest_heights_m:
                T_obj = self._on_rest_plane(T_obj, T_cam_marker, T_table_cam, spec, self.config.rest_heights_m[obj])
            a, b = img[2] - img[0], img[3] - img[1]
            area = 0.5 * abs(float(a[0] * b[1] - a[1] * b[0]))
            out.append(MarkerObservation(obj, int(mid), camera.name, T_obj, T_cam_marker, area, err))
        return out

    @staticmethod
    def _on_rest_plane(T_obj: Pose3D, T_cam_marker: Pose3D, T_table_cam: Pose3D, spec: MarkerSpec,
                       rest_height_m: float) -> Pose3D:
        """Upright object at ``rest_height_m``: keep the yaw, slide the marker centre along the camera ray
        onto the plane z = rest height + marker height in the object."""
        upright = Pose3D(np.array([T_obj.position[0], T_obj.position[1], rest_height_m]),
                         axis_angle_to_quat([0.0, 0.0, T_obj.yaw]))
        offset = upright.rotation @ spec.pose_in_object.position  # object origin -> marker centre, table frame
        z_marker = rest_height_m + offset[2]
        origin = T_table_cam.position
        ray = T_table_cam.rotation @ T_cam_marker.position
        if abs(ray[2]) < 1e-6:
            return upright
        lam = (z_marker - origin[2]) / ray[2]
        if lam <= 0:
            return upright
        marker_centre = origin + lam * ray
        return Pose3D(marker_centre - offset, upright.quat)

    def _fuse(self, obs: list[MarkerObservation]) -> Pose3D:
        w = np.array([o.area_px for o in obs])
        w = w / w.sum()
        p = np.sum([wi * o.object_pose.position for wi, o in zip(w, obs, strict=True)], axis=0)
        if self.config.planar:
            yaws = np.array([o.object_pose.yaw for o in obs])
            yaw = math.atan2(float(w @ np.sin(yaws)), float(w @ np.cos(yaws)))
            return Pose3D(p, axis_angle_to_quat([0.0, 0.0, yaw]))
        q0 = obs[0].object_pose.quat
        qs = np.array([o.object_pose.quat * (1 if np.dot(o.object_pose.quat, q0) >= 0 else -1) for o in obs])
        return Pose3D(p, w @ qs)

    def read(self) -> TrackerFrame:
        self.require_connected()
        stamp = self._now()
        observations: dict[str, list[MarkerObservation]] = {n: [] for n in self.object_names}
        for cam in self.cameras:
            for o in self.detect(cam.capture_color(), cam):
                observations[o.object_name].append(o)
        out: dict[str, TrackedObject] = {}
        for name, obs in observations.items():
            if obs:
                out[name] = TrackedObject(name, self._fuse(obs), False, stamp)
            else:
                prev = self._last.get(name)
                out[name] = TrackedObject(name, prev.pose, True, prev.last_seen_s) if prev else \
                    TrackedObject(name, Pose3D.identity(), True, float("nan"))
        self._last.update({k: v for k, v in out.items() if not v.lost})
        self.check_fresh(stamp, self._now())
        return TrackerFrame(stamp, out)

"""What the rig's object trackers see, for the simulated tracker: ArUco markers hidden by the hand, the arm
and the other objects, or a markerless tracker that needs enough of the object in view (seeded).

**Visibility** is geometric, from the world's cameras: a ray cast (``mj_multiRay``) from a camera to a
point on an object meets whatever the camera renders in between (every geom with a visible colour: the
hand, the arm, the other objects, the table), so a point is visible exactly when the pixel it projects
to shows it in the rendered view (the tests compare both). Occlusion is therefore computed from the
views, never drawn at random; only the pose errors are random.

**ArUco** (:class:`ArucoModelConfig`, the real rig's :class:`~hardware.drivers.aruco.ArucoTracker`).
Each object carries a marker on its top face and, where a side face is large enough, one on each side
face of its bounding box (:func:`object_markers`, the layout of the example rig file); a cylinder carries
``cylinder_side_markers`` around its side instead, each as wide as a print bent round the can by at most
``max_bend_m`` allows (the paper affixes several markers so that one stays in view). A marker is
detected in a camera when

1. its face turns towards the camera by at most ``max_view_angle_rad``,
2. its projected square lies inside the image with every side at least ``min_marker_px`` (the real
   driver's threshold), and
3. rays to its centre and its four corners arrive unobstructed (a detector needs the whole border).

A detection's error is what the driver's planar estimate makes of a corner error of ``corner_noise_px``
(per axis): the centre pixel moves by half that and is back-projected onto the marker's plane (the
driver's rest-plane intersection, so grazing views err more); the yaw error is ``corner_noise_px / side``
(rad, side in px) for a top marker, whose yaw is the in-plane angle of its edges, and that over
``max(sin(view angle), 0.3)`` for a side marker, whose yaw is an out-of-plane rotation (poorly
conditioned face-on); the tilt error the other way round. Each camera adds a fixed extrinsic
calibration bias per trial (``extrinsic_position_sigma_m``, ``extrinsic_yaw_sigma_rad``). Detections are
averaged weighted by their image areas, as the driver does; an object no camera detects is lost.

The markerless model is in :mod:`hardware.sim.markerless_model`, the sight geometry both share
(rays, camera views, pose errors) in :mod:`hardware.sim.sight`.

Sources and figures: docs/hardware.md, "Simulated object tracking".
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal, get_args

import mujoco
import numpy as np

from ..errors import ConfigError, check_choice
from ..geometry import Pose3D, rot_z
from .sight import LIFT_M, SightView, perturbed, quats_to_mats, require_cameras, unobstructed, world_views

if TYPE_CHECKING:
    from ..scene.schema import ObjectBase
    from .world import SimWorld

__all__ = ["TRACKER_MODELS", "ArucoModel", "ArucoModelConfig", "Marker", "TrackerModel", "cylinder_markers",
           "object_markers"]

TrackerModel = Literal["exact", "aruco", "markerless"]
"""How the simulated tracker measures poses: ``exact`` the simulator state (with optional white noise),
``aruco`` markers seen by the world's cameras, ``markerless`` the visible share of the object."""
TRACKER_MODELS: tuple[TrackerModel, ...] = get_args(TrackerModel)
UnmarkedTracking = Literal["markerless", "lost"]
"""What tracks the objects the ArUco markers cannot (:attr:`ArucoModelConfig.unmarked`)."""

@dataclass(frozen=True)
class ArucoModelConfig:
    """Marker layout, detection limits and errors of the simulated ArUco tracker (m, rad, px)."""

    marker_side_m: float = 0.06
    """Largest side of the black square: markers as large as their face allows, up to this (from 1.2 m a
    4 cm top marker seen obliquely is under the driver's 10 px in a 640 x 480 view)."""
    face_fill: float = 0.7
    """A marker covers at most this share of its face's shorter side."""
    min_side_m: float = 0.015
    """Faces that would take only a smaller marker carry none."""
    side_markers: bool = True
    """Markers on the side faces too (a cylinder's round its side)."""
    cylinder_side_markers: int = 4
    """Markers evenly spaced round a cylinder's side, at half its height (0: top only)."""
    max_bend_m: float = 0.003
    """Deepest bend (sagitta) of a marker printed round a curved face; it caps the side (a 3.3 cm radius can
    takes 2.75 cm markers). Its four corners stay on one plane, the chord's, and its curved edges bow by
    under a pixel in the images, inside the detector's polygon tolerance (3 % of the perimeter)."""
    corner_noise_px: float = 0.3
    """RMS corner error per axis after sub-pixel refinement."""
    min_marker_px: float = 10.0
    """Shortest projected side a detection needs (the driver's ``ArucoTrackerConfig.min_marker_px``)."""
    ray_corner_scale: float = 1.0
    """The visibility rays go to the marker's centre and its corners scaled by this about the centre (1: the
    black square's corners; the printed white quiet zone reaches 1.5)."""
    max_view_angle_rad: float = math.radians(75.0)
    """Largest angle between the marker's normal and the direction to the camera that still detects."""
    extrinsic_position_sigma_m: float = 0.0015
    """Per-camera calibration bias of the position (per axis on the table), drawn once per trial."""
    extrinsic_yaw_sigma_rad: float = math.radians(0.2)
    """Per-camera calibration bias of the yaw, drawn once per trial."""
    unmarked: UnmarkedTracking = "markerless"
    """What tracks the objects the markers cannot: those on which no marker fits (a rock's uneven top) or
    whose markers no camera detects where they stand at the start. ``markerless``: the markerless model
    (:mod:`hardware.sim.markerless_model`; a rig runs a markerless tracker such as the paper's FoundationPose
    beside the ArUco one for them); ``lost``: nothing, they stay lost."""

    def __post_init__(self) -> None:
        for name in ("marker_side_m", "face_fill", "min_side_m", "min_marker_px", "ray_corner_scale"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"ArucoModelConfig.{name} must be > 0, got {getattr(self, name)}")
        if self.cylinder_side_markers < 0:
            raise ConfigError(f"ArucoModelConfig.cylinder_side_markers must be >= 0, got {self.cylinder_side_markers}")
        for name in ("corner_noise_px", "extrinsic_position_sigma_m", "extrinsic_yaw_sigma_rad", "max_bend_m"):
            if getattr(self, name) < 0:
                raise ConfigError(f"ArucoModelConfig.{name} must be >= 0, got {getattr(self, name)}")
        check_choice(self.unmarked, get_args(UnmarkedTracking), "ArucoModelConfig.unmarked")
        if not 0 < self.max_view_angle_rad < math.pi / 2:
            raise ConfigError(f"ArucoModelConfig.max_view_angle_rad must be in (0, pi/2), got {self.max_view_angle_rad}")


@dataclass(frozen=True)
class Marker:
    """One square marker on an object, object frame: centre (3,) m, unit normal (3,) out of the face,
    unit in-face axis (3,) (the printed x), side of the black square (m) and, for a print bent round a
    cylinder, how far its corners lie behind the centre along the normal (m, the bend's sagitta)."""

    centre: np.ndarray
    normal: np.ndarray
    axis: np.ndarray
    side_m: float
    bend_m: float = 0.0

    @property
    def pose(self) -> Pose3D:
        """T_object_marker: origin at the centre, x the printed x (``axis``), z out of the face (the marker
        frame of :mod:`hardware.drivers.aruco`)."""
        return Pose3D.from_rotation(np.stack([self.axis, np.cross(self.normal, self.axis), self.normal], axis=1),
                                    self.centre)

    def corners(self) -> np.ndarray:
        """(4, 3) corners, object frame."""
        h = self.side_m / 2
        up = np.cross(self.normal, self.axis)
        return (self.centre - self.bend_m * self.normal
                + h * np.array([-self.axis + up, self.axis + up, self.axis - up, -self.axis - up]))

    @property
    def on_top(self) -> bool:
        return bool(self.normal[2] > 0.5)


def object_markers(obj: ObjectBase, cfg: ArucoModelConfig) -> tuple[Marker, ...]:
    """The markers of ``obj``: one on the top face of its bounding box, and one per side face tall and wide
    enough (a cylinder: :func:`cylinder_markers` round its side), each as large as ``cfg`` allows."""
    lo, hi = obj.local_bounds()
    ext, mid = hi - lo, (lo + hi) / 2.0
    out = []
    side = min(cfg.marker_side_m, cfg.face_fill * float(min(ext[0], ext[1])))
    if side >= cfg.min_side_m:
        out.append(Marker(np.array([mid[0], mid[1], hi[2]]), np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]),
                          side))
    if not cfg.side_markers:
        return tuple(out)
    if getattr(obj, "shape", "") == "cylinder":
        return tuple(out) + cylinder_markers(float(ext[0]) / 2.0, mid, float(ext[2]), cfg)
    for k in (0, 1):
        side = min(cfg.marker_side_m, cfg.face_fill * float(min(ext[1 - k], ext[2])))
        if side < cfg.min_side_m:
            continue
        for sign in (1.0, -1.0):
            n = np.zeros(3)
            n[k] = sign
            c = mid.copy()
            c[k] = hi[k] if sign > 0 else lo[k]
            out.append(Marker(c, n, np.cross([0.0, 0.0, 1.0], n), side))
    return tuple(out)


def cylinder_markers(radius_m: float, mid: np.ndarray, height_m: float, cfg: ArucoModelConfig) -> tuple[Marker, ...]:
    """``cfg.cylinder_side_markers`` markers evenly round a cylinder (radius, bounding-box centre (3,) and
    height, m) at half its height, object frame: a print bent round the side, its centre on the surface, its
    corners on the chord whose bend is ``cfg.max_bend_m`` (none where that is under ``cfg.min_side_m``)."""
    bend = min(cfg.max_bend_m, radius_m)
    chord = 2.0 * math.sqrt(max(radius_m ** 2 - (radius_m - bend) ** 2, 0.0))
    side = min(cfg.marker_side_m, cfg.face_fill * height_m, chord)
    if side < cfg.min_side_m or cfg.cylinder_side_markers == 0:
        return ()
    out = []
    for k in range(cfg.cylinder_side_markers):
        a = 2.0 * math.pi * k / cfg.cylinder_side_markers
        n = np.array([math.cos(a), math.sin(a), 0.0])
        out.append(Marker(mid + radius_m * n, n, np.cross([0.0, 0.0, 1.0], n), side,
                          radius_m - math.sqrt(radius_m ** 2 - (side / 2) ** 2)))
    return tuple(out)


def _on_surface(world: SimWorld, name: str, markers: tuple[Marker, ...]) -> tuple[Marker, ...]:
    """The markers whose centre lies on the object's surface (a compound or mesh object's bounding-box face
    may be open air there): a ray from 5 cm out along the normal meets the object's own geom within 3 mm of
    the centre."""
    pose, index = world.object_pose(name), world.object_names.index(name) + 1
    R = pose.rotation
    geom = np.zeros(1, dtype=np.int32)
    out = []
    for mk in markers:
        n = R @ mk.normal
        start = pose.position + R @ mk.centre + 0.05 * n
        dist = mujoco.mj_ray(world.model, world.data, start, -n, None, 1, -1, geom)
        if dist >= 0 and abs(dist - 0.05) <= 0.003 and world.geom_object_index[geom[0]] == index:
            out.append(mk)
    return tuple(out)


def _fuse(owner: np.ndarray, position: np.ndarray, R: np.ndarray, weight: np.ndarray, count: int) -> list:
    """Per object ``0 .. count-1``: the area-weighted mean position and yaw of its detections (``owner``
    (N,) object index, ``position`` (N, 3), ``R`` (N, 3, 3), ``weight`` (N,)), with the orientation of its
    heaviest detection turned to that yaw; None for an object without detections."""
    yaw = np.arctan2(R[:, 1, 0], R[:, 0, 0])
    total = np.bincount(owner, weight, count)
    p = np.column_stack([np.bincount(owner, weight * position[:, i], count) for i in range(3)])
    mean_yaw = np.arctan2(np.bincount(owner, weight * np.sin(yaw), count), np.bincount(owner, weight * np.cos(yaw), count))
    order = np.lexsort((weight, owner))  # by object, heaviest last
    best = np.full(count, -1)
    best[owner[order]] = order
    out: list[Pose3D | None] = [None] * count
    for k in np.flatnonzero(total > 0):
        b = best[k]
        out[int(k)] = Pose3D.from_rotation(rot_z(float(mean_yaw[k] - yaw[b])) @ R[b], p[k] / total[k])
    return out


class ArucoModel:
    """ArUco detection of every object of ``world`` from its cameras (see the module docstring)."""

    def __init__(self, world: SimWorld, config: ArucoModelConfig, rng: np.random.Generator):
        require_cameras(world, "aruco")
        self.world, self.config, self.rng = world, config, rng
        self.markers = {n: _on_surface(world, n, object_markers(world.scene.object(n), config))
                        for n in world.object_names}
        flat = [(k, mk) for k, n in enumerate(world.object_names) for mk in self.markers[n]]
        self._owner = np.array([k for k, _ in flat], dtype=int)
        """Object index (into ``world.object_names``) of each marker (M,)."""
        self._local = np.array([np.vstack([mk.centre, mk.corners()]) for _, mk in flat]).reshape(-1, 5, 3)
        """Centre and corners (M, 5, 3), object frame."""
        self._normal = np.array([mk.normal for _, mk in flat]).reshape(-1, 3)
        self._on_top = np.array([mk.on_top for _, mk in flat], dtype=bool)
        self._static_views: list[SightView] | None = None
        self._bias = {c: (rng.normal(0.0, config.extrinsic_position_sigma_m, 2),
                          float(rng.normal(0.0, config.extrinsic_yaw_sigma_rad))) for c in world.camera_names}

    def _views(self) -> list[SightView]:
        """The world's cameras (computed once when none moves with a body)."""
        if self._static_views is None:
            views = world_views(self.world)
            if not np.any(self.world.model.cam_bodyid):
                self._static_views = views
            return views
        return self._static_views

    def measure(self, poses: dict[str, Pose3D]) -> dict[str, Pose3D | None]:
        """The tracked pose of every object of the world (``poses``: their true poses, by name), None where no
        camera detects it."""
        names = self.world.object_names
        rows, centre, R = self._sightings(poses)
        if not rows:
            return {n: None for n in names}
        view_idx, seen, uv, side_px, cos_view = (np.concatenate(x) for x in zip(*rows, strict=True))
        owner, position, R_est, area = self._detect(view_idx, seen, uv, side_px, cos_view, centre[seen], R[seen])
        return dict(zip(names, _fuse(owner, position, R_est, area, len(names)), strict=True))

    def untracked(self, poses: dict[str, Pose3D]) -> tuple[str, ...]:
        """The objects no camera can track at ``poses`` (true poses, by name): no marker fits on them, or none
        of theirs is detected (no noise is drawn)."""
        rows, _, _ = self._sightings(poses)
        detected = set(self._owner[np.concatenate([r[1] for r in rows])].tolist()) if rows else set()
        return tuple(n for k, n in enumerate(self.world.object_names) if k not in detected)

    def _sightings(self, poses: dict[str, Pose3D]) -> tuple[list[tuple], np.ndarray, np.ndarray]:
        """Which markers each camera detects at ``poses``: per camera with detections (camera index (S,),
        marker index (S,), projected centre and corners (S, 5, 2) px, mean side (S,) px, view-angle cosine
        (S,)), with every marker's centre (M, 3) and its object's rotation (M, 3, 3), table frame."""
        cfg = self.config
        names = self.world.object_names
        R_obj = quats_to_mats(np.array([poses[n].quat for n in names]).reshape(-1, 4))
        p_obj = np.array([poses[n].position for n in names]).reshape(-1, 3)
        R, p = R_obj[self._owner], p_obj[self._owner]
        pts = np.einsum("mij,mkj->mki", R, self._local) + p[:, None, :]  # (M, 5, 3) centre, corners
        normal = np.einsum("mij,mj->mi", R, self._normal)
        centre = pts[:, 0]
        tests = centre[:, None, :] + cfg.ray_corner_scale * (pts - centre[:, None, :]) + LIFT_M * normal[:, None, :]
        cos_max = math.cos(cfg.max_view_angle_rad)
        rows: list[tuple] = []
        for v, view in enumerate(self._views()):
            to_cam = view.t - centre
            cos_view = np.einsum("mi,mi->m", normal, to_cam) / np.sqrt(np.einsum("mi,mi->m", to_cam, to_cam))
            uv, z = view.project(pts.reshape(-1, 3))
            inside = view.inside(uv, z).reshape(-1, 5).all(axis=1)
            uv = uv.reshape(-1, 5, 2)
            edge = uv[:, 1:] - uv[:, [4, 1, 2, 3]]
            sides = np.sqrt(np.einsum("mki,mki->mk", edge, edge))  # (M, 4) px
            cand = np.flatnonzero((cos_view >= cos_max) & inside & (sides.min(axis=1) >= cfg.min_marker_px))
            if len(cand) == 0:
                continue
            seen = cand[unobstructed(self.world, view.t, tests[cand].reshape(-1, 3)).reshape(-1, 5).all(axis=1)]
            if len(seen):
                rows.append((np.full(len(seen), v), seen, uv[seen], sides[seen].mean(axis=1), cos_view[seen]))
        return rows, centre, R

    def _detect(self, view_idx: np.ndarray, seen: np.ndarray, uv: np.ndarray, side_px: np.ndarray,
                cos_view: np.ndarray, centre: np.ndarray, R: np.ndarray) -> tuple:
        """Detections (S,) of markers ``seen`` in cameras ``view_idx`` (indices into :meth:`_views`): (object
        index (S',), position (S', 3), rotation (S', 3, 3), image area px^2 (S',)) from the projected centre
        and corners ``uv`` (S, 5, 2), mean side px (S,), view-angle cosines (S,), true marker centres (S, 3)
        and object rotations (S, 3, 3); grazing rays that miss the marker's plane are dropped."""
        cfg, rng = self.config, self.rng
        views = self._views()
        cam_R = np.array([views[v].R for v in view_idx])
        cam_t = np.array([views[v].t for v in view_idx])
        k = np.array([(views[v].fx, views[v].fy, views[v].cx, views[v].cy) for v in view_idx])
        px = uv[:, 0] + rng.normal(0.0, cfg.corner_noise_px / 2.0, (len(seen), 2))
        d = np.column_stack([(px[:, 0] - k[:, 2]) / k[:, 0], (px[:, 1] - k[:, 3]) / k[:, 1], np.ones(len(seen))])
        ray = np.einsum("sij,sj->si", cam_R, d)
        ok = np.abs(ray[:, 2]) >= 1e-3
        lam = np.where(ok, (centre[:, 2] - cam_t[:, 2]) / np.where(ok, ray[:, 2], 1.0), -1.0)
        ok &= lam > 0
        bias = np.array([np.append(*self._bias[views[v].name]) for v in view_idx])  # (S, 3): x, y, yaw
        c_est = cam_t + lam[:, None] * ray
        c_est[:, :2] += bias[:, :2]
        in_plane = cfg.corner_noise_px / side_px
        out_of_plane = in_plane / np.maximum(np.sqrt(np.clip(1.0 - cos_view ** 2, 0.0, 1.0)), 0.3)
        top = self._on_top[seen]
        yaw_sigma, tilt_sigma = np.where(top, in_plane, out_of_plane), np.where(top, out_of_plane, in_plane)
        R_est = perturbed(R, rng.normal(0.0, 1.0, len(seen)) * yaw_sigma + bias[:, 2],
                           rng.normal(0.0, 1.0, len(seen)) * tilt_sigma, rng)
        position = c_est - np.einsum("sij,sj->si", R_est, self._local[seen, 0])
        a, b = uv[:, 3] - uv[:, 1], uv[:, 4] - uv[:, 2]
        area = 0.5 * np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
        return self._owner[seen][ok], position[ok], R_est[ok], area[ok]

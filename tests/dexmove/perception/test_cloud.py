"""The object point cloud from the three simulated depth cameras: accuracy, silhouette filter, masks, seeds."""

from __future__ import annotations

import numpy as np
import pytest

from dexmove.data import POINT_CLOUD_SIZE
from dexmove.perception import (
    DepthClusterMasks,
    MaskProvider,
    ObjectCloudConfig,
    SegmentationMasks,
    capture_views,
    farthest_point_sampling,
    object_point_cloud,
    perceive_object,
    sample_fixed,
)
from hardware.errors import ConfigError, DeviceError, StaleSensorError
from hardware.geometry import Pose3D
from hardware.scene import load_default_scene
from hardware.sim import CameraNoiseConfig, SimSensorsConfig, WorldConfig, build_sim

pytestmark = pytest.mark.render

BOOK_SIZE = np.array([0.21, 0.15, 0.03])
BOOK_XY = np.array([-0.15, -0.22])


def _box_distance(points: np.ndarray, centre: np.ndarray, size: np.ndarray) -> np.ndarray:
    """Distance (N,) of points to the surface of an axis-aligned box."""
    q = np.abs(points - centre) - size / 2
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
    inside = np.minimum(np.max(q, axis=1), 0.0)
    return outside + np.abs(inside)


@pytest.fixture(scope="module")
def sim():
    """The default desk with the mouse placed 3 cm from the book's +x face; 320x240 cameras without sensor
    errors (the pipeline's own accuracy), captured once."""
    scene = load_default_scene()
    mouse_x = BOOK_XY[0] + BOOK_SIZE[0] / 2 + 0.0575 + 0.03
    objects = [o.with_pose(mouse_x, BOOK_XY[1], 0.0) if o.name == "mouse" else o for o in scene.objects]
    scene = scene.model_copy(update={"objects": objects})
    world, rig = build_sim(scene, WorldConfig(camera_width=320, camera_height=240),
                           sensors=SimSensorsConfig(camera=CameraNoiseConfig.ideal()))
    world.teleport_wrist(Pose3D(np.array([-0.75, 0.0, 0.55]), np.array([0.0, 1.0, 0.0, 0.0])))  # out of view
    with rig:
        world.advance(0.2)
        frames = capture_views(rig.cameras)
        yield world, rig, frames


def test_book_cloud_matches_its_box(sim):
    world, rig, frames = sim
    cloud = object_point_cloud(frames, "book", SegmentationMasks())
    pts = cloud.points.astype(float)
    assert pts.shape == (POINT_CLOUD_SIZE, 3) and cloud.points.dtype == np.float32
    centre = np.array([*BOOK_XY, BOOK_SIZE[2] / 2])
    d = _box_distance(pts, centre, BOOK_SIZE)
    assert np.max(d) < 0.004 and np.mean(d) < 0.0015, (np.max(d), np.mean(d))
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    assert np.allclose(lo[:2], centre[:2] - BOOK_SIZE[:2] / 2, atol=0.004), lo
    assert np.allclose(hi, centre + BOOK_SIZE / 2, atol=0.004), hi
    top = pts[:, 2] > BOOK_SIZE[2] - 0.002
    assert top.mean() > 0.3  # the top face is covered...
    assert np.ptp(pts[top, 0]) > 0.19 and np.ptp(pts[top, 1]) > 0.13  # ...across its whole extent
    assert set(cloud.per_view) == {"elbow", "left", "right"} and min(cloud.per_view.values()) > 0


class _SloppyRight(MaskProvider):
    """Exact masks except the right camera's, dilated by 8 px: it takes in table and mouse pixels."""

    def masks(self, frames, object_name, object_pose=None):
        import cv2

        m = SegmentationMasks().masks(frames, object_name)
        m["right"] = cv2.dilate(m["right"].astype(np.uint8), np.ones((17, 17), np.uint8)).astype(bool)
        return m


def test_silhouette_filter_removes_table_and_neighbour_points(sim):
    world, rig, frames = sim
    centre = np.array([*BOOK_XY, BOOK_SIZE[2] / 2])
    raw = object_point_cloud(frames, "book", _SloppyRight(), ObjectCloudConfig(silhouette=False, outlier_neighbors=0))
    filtered = object_point_cloud(frames, "book", _SloppyRight(), ObjectCloudConfig(silhouette=True))
    d_raw = _box_distance(raw.points.astype(float), centre, BOOK_SIZE)
    d_filtered = _box_distance(filtered.points.astype(float), centre, BOOK_SIZE)
    assert np.mean(d_raw > 0.006) > 0.05 and d_raw.max() > 0.05  # the sloppy mask lets in table, keyboard, mouse
    assert np.mean(d_filtered > 0.006) < 0.25 * np.mean(d_raw > 0.006)
    # what remains off the box is table in the strip the book itself hides from the other views (a visual
    # hull cannot carve what no view sees): close to the book and on the table, never another object
    assert d_filtered.max() < 0.03, d_filtered.max()
    off = d_filtered > 0.006
    assert np.all(filtered.points[off, 2] < 0.004)
    assert filtered.counts["silhouette"] < filtered.counts["fused"]
    mouse_side = (filtered.points[:, 0] > BOOK_XY[0] + BOOK_SIZE[0] / 2 + 0.005) & (filtered.points[:, 2] > 0.004)
    assert not np.any(mouse_side)


def test_depth_cluster_masks_separate_the_book_from_the_mouse(sim):
    world, rig, frames = sim
    pose = rig.tracker.read()["book"].pose
    cloud = object_point_cloud(frames, "book", DepthClusterMasks(), object_pose=pose)
    centre = np.array([*BOOK_XY, BOOK_SIZE[2] / 2])
    d = _box_distance(cloud.points.astype(float), centre, BOOK_SIZE)
    assert np.mean(d < 0.005) > 0.97, np.percentile(d, [50, 95, 99])
    with pytest.raises(ConfigError, match="needs the tracked pose"):
        DepthClusterMasks().masks(frames, "book")


def test_deterministic_with_a_seed(sim):
    world, rig, frames = sim
    for sampling in ("fps", "random"):
        a = object_point_cloud(frames, "book", SegmentationMasks(), ObjectCloudConfig(sampling=sampling, seed=3))
        b = object_point_cloud(frames, "book", SegmentationMasks(), ObjectCloudConfig(sampling=sampling, seed=3))
        c = object_point_cloud(frames, "book", SegmentationMasks(), ObjectCloudConfig(sampling=sampling, seed=4))
        assert np.array_equal(a.points, b.points)
        assert not np.array_equal(a.points, c.points)


def test_perceive_object_on_the_rig_and_its_errors(sim):
    world, rig, frames = sim
    cloud = perceive_object(rig, "large can", config=ObjectCloudConfig(num_points=256))
    r = np.hypot(cloud.points[:, 0] - 0.19, cloud.points[:, 1] + 0.20)
    assert cloud.points.shape == (256, 3) and np.all(r < 0.054) and cloud.points[:, 2].max() == pytest.approx(0.12, abs=0.004)
    with pytest.raises(ConfigError, match="does not know object 'teapot'"):
        object_point_cloud(frames, "teapot", SegmentationMasks())
    no_seg = {k: type(f)(f.stamp_s, f.color, f.depth_m, f.intrinsics, f.camera_pose) for k, f in frames.items()}
    with pytest.raises(DeviceError, match="gives no segmentation"):
        object_point_cloud(no_seg, "book", SegmentationMasks())
    rig.cameras["left"].stall(1.0)
    world.advance(0.5)
    with pytest.raises(StaleSensorError, match="left"):
        perceive_object(rig, "book")


def test_fixed_n_sampling():
    rng = np.random.default_rng(0)
    pts = rng.uniform(-1, 1, (500, 3))
    idx = farthest_point_sampling(pts, 50, np.random.default_rng(1))
    assert len(set(idx.tolist())) == 50
    chosen = pts[idx]
    # farthest-point samples are spread out: their smallest pairwise gap beats a random subset's
    gaps = np.linalg.norm(chosen[:, None] - chosen[None], axis=2) + np.eye(50) * 9
    rand = pts[:50]
    rgaps = np.linalg.norm(rand[:, None] - rand[None], axis=2) + np.eye(50) * 9
    assert gaps.min() > 2 * rgaps.min()
    few = sample_fixed(pts[:10], 32, "fps", 0)
    assert few.shape == (32, 3) and np.array_equal(few[:10], pts[:10])
    with pytest.raises(ConfigError, match="no points"):
        sample_fixed(pts[:0], 4, "random", 0)
    with pytest.raises(ConfigError, match="sampling must be"):
        ObjectCloudConfig(sampling="grid")  # type: ignore[arg-type]


def test_farthest_point_sampling_is_seeded_and_matches_the_greedy_choice():
    from dexmove.perception.cloud import _farthest_point_indices

    pts = np.random.default_rng(5).normal(size=(800, 3))
    idx = farthest_point_sampling(pts, 100, np.random.default_rng(2))
    again = farthest_point_sampling(pts, 100, np.random.default_rng(2))
    greedy = _farthest_point_indices(pts, 100, int(idx[0]))
    assert np.array_equal(idx, again)
    assert idx[0] == greedy[0] and set(idx.tolist()) == set(greedy.tolist())  # open3d picks the greedy set
    doubled = np.concatenate([pts[:50], pts[:50]])  # repeated points: the indices come from the greedy loop
    assert len(set(farthest_point_sampling(doubled, 30, np.random.default_rng(2)).tolist())) == 30


def test_geometry_capture_skips_only_the_colour(sim):
    world, rig, frames = sim
    cam = rig.cameras["elbow"]
    full, geo = cam.capture(), cam.capture_geometry()
    assert np.array_equal(full.depth_m, geo.depth_m) and np.array_equal(full.segmentation, geo.segmentation)
    assert full.color.any() and not geo.color.any() and geo.color.shape == full.color.shape
    renderers = {id(c._renderer) for c in rig.cameras.values()}
    assert len(renderers) == 1  # the three same-size cameras share one GL context


def test_the_cloud_holds_up_under_realistic_sensor_errors():
    scene = load_default_scene()
    world, rig = build_sim(scene, WorldConfig(camera_width=320, camera_height=240), seed=3)  # realistic default
    world.teleport_wrist(Pose3D(np.array([-0.75, 0.0, 0.55]), np.array([0.0, 1.0, 0.0, 0.0])))
    with rig:
        world.advance(0.2)
        cloud = perceive_object(rig, "book")
    centre = np.array([*BOOK_XY, BOOK_SIZE[2] / 2])
    d = _box_distance(cloud.points.astype(float), centre, BOOK_SIZE)
    # depth noise of a few mm at 0.6-1 m and moved mask edges: most points still within 5 mm of the box
    assert np.median(d) < 0.004 and np.mean(d < 0.01) > 0.9
    assert np.linalg.norm(cloud.points.mean(axis=0)[:2] - BOOK_XY) < 0.015


def test_reading_only_the_object_box_gives_the_whole_frame_cloud(sim):
    from dexmove.perception import object_rois

    world, rig, frames = sim
    world.advance(1.0)  # past the stall of the left camera an earlier test started
    for name in ("book", "mouse", "large can"):
        boxed = perceive_object(rig, name)
        whole = perceive_object(rig, name, config=ObjectCloudConfig(roi_margin_m=None))
        assert np.array_equal(boxed.points, whole.points) and boxed.per_view == whole.per_view
    corners = np.array([[-0.2, -0.25, 0.0], [-0.1, -0.2, 0.03]])
    rois = object_rois(rig.cameras, corners)
    for view, (u0, v0, u1, v1) in rois.items():
        k = rig.cameras[view].intrinsics
        assert 0 <= u0 < u1 <= k.width and 0 <= v0 < v1 <= k.height
        assert (u1 - u0) * (v1 - v0) < 0.25 * k.width * k.height  # a small part of the image is read
    frame = rig.cameras["elbow"].capture_geometry(rois["elbow"])
    u0, v0, u1, v1 = rois["elbow"]
    outside = np.ones(frame.depth_m.shape, bool)
    outside[v0:v1, u0:u1] = False
    assert not frame.depth_m[outside].any() and frame.depth_m[~outside].all()

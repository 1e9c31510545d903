"""The simulated trackers: ArUco markers hidden by the hand (ray-cast visibility that agrees with the
rendered views), pose errors of the documented size, the markerless model, and the rig settings."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hardware.errors import ConfigError
from hardware.geometry import Pose3D
from hardware.sim import SimRigSettings, build_sim_rig, tracker_model_for
from hardware.sim.devices import SimObjectTracker, TrackerNoiseConfig
from hardware.sim.markerless_model import MarkerlessModel, MarkerlessModelConfig
from hardware.sim.sight import LIFT_M, unobstructed
from hardware.sim.tracker_model import ArucoModel, ArucoModelConfig, object_markers

HOVER_M = 0.22
"""Wrist height over an object's top at which the fingertips hover about 2 cm above it (hiding a top marker)."""


def _hand_over(world, name: str, above_m: float = HOVER_M) -> None:
    """Teleport the wrist (home orientation) ``above_m`` over the top of object ``name``."""
    pose = world.object_pose(name)
    top = world.scene.object(name).local_bounds()[1][2]
    world.teleport_wrist(Pose3D(pose.position + [0.0, 0.0, top + above_m], world.wrist_pose().quat))


@pytest.fixture()
def world():
    w, _ = build_sim_rig(SimRigSettings(perception="model", tracker="exact"))
    return w


def test_marker_layout_follows_the_faces():
    from hardware.scene import load_scene, resolve_scene

    scene = load_scene(resolve_scene(None))
    cfg = ArucoModelConfig()
    book = object_markers(scene.object("book"), cfg)
    assert len(book) == 5 and book[0].on_top and not any(m.on_top for m in book[1:])
    assert all(cfg.min_side_m <= m.side_m <= cfg.marker_side_m for m in book)
    can = object_markers(scene.object("small can"), cfg)
    assert len(can) == 1 + cfg.cylinder_side_markers and can[0].on_top
    radius = scene.object("small can").local_bounds()[1][0]
    for mk in can[1:]:  # round the side, facing out, bent by at most max_bend_m
        np.testing.assert_allclose(np.linalg.norm(mk.centre[:2]), radius)
        np.testing.assert_allclose(mk.normal[:2], mk.centre[:2] / radius)
        half = mk.side_m / 2
        assert radius - math.sqrt(radius ** 2 - half ** 2) == pytest.approx(mk.bend_m) and mk.bend_m <= cfg.max_bend_m
        np.testing.assert_allclose(np.linalg.norm(mk.corners()[:, :2], axis=1), radius)  # the corners on the can
    assert len(object_markers(scene.object("small can"), ArucoModelConfig(cylinder_side_markers=0))) == 1
    with pytest.raises(ConfigError, match="cylinder_side_markers"):
        ArucoModelConfig(cylinder_side_markers=-1)
    corners = book[0].corners()
    np.testing.assert_allclose(np.linalg.norm(corners[0] - corners[1]), book[0].side_m)
    np.testing.assert_allclose(corners.mean(axis=0), book[0].centre)


def test_markers_in_open_air_are_dropped(world):
    """A compound or mesh object's bounding-box face is not its surface everywhere: only markers on the
    object itself are kept."""
    model = ArucoModel(world, ArucoModelConfig(), np.random.default_rng(0))
    for name in world.object_names:
        laid_out = object_markers(world.scene.object(name), model.config)
        assert 1 <= len(model.markers[name]) <= len(laid_out)
    assert len(model.markers["book"]) == 5  # a box: every face is a surface


@pytest.mark.render
def test_ray_visibility_agrees_with_the_rendered_segmentation():
    """What the ray cast calls visible is what the camera's segmentation shows at that pixel, with the
    hand over an object hiding some markers."""
    w, rig = build_sim_rig(SimRigSettings(perception="camera", tracker="exact", sensors="ideal"))
    model = ArucoModel(w, ArucoModelConfig(), np.random.default_rng(0))
    _hand_over(w, "mouse")
    agree = hidden = total = 0
    with rig:
        for cam in rig.cameras.values():
            frame = cam.capture_geometry()
            k, T = frame.intrinsics, frame.camera_pose
            for i, name in enumerate(w.object_names):
                pose = w.object_pose(name)
                for mk in model.markers[name]:
                    c = pose.transform_points(mk.centre[None])[0]
                    n = pose.rotation @ mk.normal
                    to_cam = T.position - c
                    if n @ to_cam < math.cos(model.config.max_view_angle_rad) * np.linalg.norm(to_cam):
                        continue  # grazing: the model does not detect it (and its pixel is on the silhouette)
                    p = T.inverse().transform_points(c[None])[0]
                    u, v = round(k.fx * p[0] / p[2] + k.cx), round(k.fy * p[1] / p[2] + k.cy)
                    if not (1 <= u < k.width - 1 and 1 <= v < k.height - 1):
                        continue
                    patch = frame.segmentation[v - 1:v + 2, u - 1:u + 2]
                    if np.any(patch != patch[1, 1]):
                        continue  # on a silhouette edge: which side the pixel falls is a matter of rounding
                    shown = frame.segmentation[v, u] == i + 1
                    seen = bool(unobstructed(w, T.position, (c + LIFT_M * n)[None])[0])
                    total += 1
                    agree += shown == seen
                    hidden += not seen
    assert total >= 15 and hidden >= 1
    assert agree == total


def test_the_hand_over_an_object_hides_it_and_lifting_uncovers_it(world):
    tracker = SimObjectTracker(world, TrackerNoiseConfig(model="aruco"), rng=np.random.default_rng(1))
    with tracker:
        assert not any(o.lost for o in tracker.read().objects.values())
        seen_at = tracker.read()["mouse"].pose
        _hand_over(world, "mouse")
        world.step()  # a new instant: a new measurement
        frame = tracker.read()
        assert frame["mouse"].lost and frame["mouse"].pose == seen_at  # the last pose is kept
        assert not frame["book"].lost  # the others stay in view
        _hand_over(world, "mouse", HOVER_M + 0.1)
        world.step()
        assert not tracker.read()["mouse"].lost


def test_a_can_under_the_hand_stays_tracked_by_the_markers_round_its_side(world):
    """The hand over a can hides its top marker from most cameras; the markers round its side keep it in
    view in most of the hand's positions over it (tracked poses within a centimetre)."""
    top_only, round_side = ArucoModelConfig(cylinder_side_markers=0), ArucoModelConfig()
    for name in ("small can", "large can"):
        seen = {0: 0, 1: 0}
        offsets = [(dx, dy) for dx in (-0.05, 0.0, 0.05) for dy in (-0.05, 0.0, 0.05)]
        for dx, dy in offsets:
            _hand_over(world, name)
            pose = world.wrist_pose()
            world.teleport_wrist(Pose3D(pose.position + [dx, dy, 0.0], pose.quat))
            truth = world.object_poses()
            for k, cfg in enumerate((top_only, round_side)):
                est = ArucoModel(world, cfg, np.random.default_rng(k)).measure(truth)[name]
                if est is not None:
                    seen[k] += 1
                    assert np.linalg.norm(est.position[:2] - truth[name].position[:2]) < 0.01
        assert seen[0] < len(offsets) and seen[1] >= seen[0] + 3, (name, seen)


def test_aruco_errors_are_millimetres_and_a_fraction_of_a_degree(world):
    """Over many reads of a still scene: position errors of a few mm (noise plus the cameras' calibration
    bias), yaw errors under 2 degrees, tilt under 10 (the skill's back-off); the same seed repeats them."""
    def errors(seed):
        model = ArucoModel(world, ArucoModelConfig(), np.random.default_rng(seed))
        truth = world.object_poses()
        pos, yaw, tilt = [], [], []
        for _ in range(60):
            for name, est in model.measure(truth).items():
                pos.append(np.linalg.norm(est.position[:2] - truth[name].position[:2]))
                yaw.append(abs(math.remainder(est.yaw - truth[name].yaw, 2 * math.pi)))
                tilt.append(est.tilt)
        return np.array(pos), np.degrees(yaw), np.degrees(tilt)

    pos, yaw, tilt = errors(3)
    assert 0.0003 < np.sqrt(np.mean(pos ** 2)) < 0.005 and pos.max() < 0.012
    assert 0.05 < np.sqrt(np.mean(yaw ** 2)) < 2.0
    assert tilt.max() < 10.0
    np.testing.assert_array_equal(errors(3)[0], pos)
    exact = ArucoModel(world, ArucoModelConfig(corner_noise_px=0.0, extrinsic_position_sigma_m=0.0,
                                               extrinsic_yaw_sigma_rad=0.0), np.random.default_rng(0))
    truth = world.object_poses()
    for name, est in exact.measure(truth).items():
        np.testing.assert_allclose(est.position, truth[name].position, atol=1e-9)


def test_markerless_needs_enough_of_the_object_in_view(world):
    model = MarkerlessModel(world, MarkerlessModelConfig(), np.random.default_rng(0))
    assert all(p is not None for p in model.measure(world.object_poses()).values())
    _hand_over(world, "mouse")
    aruco = ArucoModel(world, ArucoModelConfig(), np.random.default_rng(0)).measure(world.object_poses())
    seen = model.measure(world.object_poses())
    assert aruco["mouse"] is None and seen["mouse"] is not None  # its top is hidden, its sides are in view
    strict = MarkerlessModel(world, MarkerlessModelConfig(min_visible_fraction=1.0), np.random.default_rng(0))
    seen = strict.measure(world.object_poses())
    assert seen["mouse"] is None and seen["book"] is not None  # every point facing a camera must be visible
    with pytest.raises(ConfigError, match="min_visible_fraction"):
        MarkerlessModelConfig(min_visible_fraction=0.0)


def test_tracker_model_choice_and_errors():
    assert tracker_model_for("realistic") == "aruco"
    assert tracker_model_for("ideal") == "exact"
    assert tracker_model_for("ideal", "markerless") == "markerless"
    with pytest.raises(ConfigError, match=r"tracker must be one of \['exact', 'aruco', 'markerless'\], got 'vicon'"):
        tracker_model_for("realistic", "vicon")
    with pytest.raises(ConfigError, match="SimRigSettings.tracker"):
        build_sim_rig(SimRigSettings(tracker="vicon"))
    with pytest.raises(ConfigError, match="TrackerNoiseConfig.model"):
        TrackerNoiseConfig(model="gps")
    with pytest.raises(ConfigError, match="max_view_angle_rad"):
        ArucoModelConfig(max_view_angle_rad=2.0)
    _, rig = build_sim_rig(SimRigSettings(perception="model"))
    assert rig.tracker.config.model == "aruco"  # realistic sensors by default


def test_the_hand_steps_aside_out_of_the_cameras_lines_of_sight():
    """After lifting over a hidden object, :func:`skills.motion.step_aside` picks the direction whose hand
    blocks no camera's view, and the tracker sees the object again."""
    from skills.base import SkillContext
    from skills.motion import step_aside

    w, rig = build_sim_rig(SimRigSettings(perception="model", tracker="aruco"))
    with rig:
        assert rig.tracker.viewpoints_m.shape == (len(w.camera_names), 3)
        _hand_over(w, "mouse")
        rig.clock.sleep(1 / 30)
        assert rig.tracker.read()["mouse"].lost
        ctx = SkillContext("test", rig, None, None)
        mouse = w.object_pose("mouse").position[:2]
        assert step_aside(rig, ctx, mouse, 0.2)
        rig.clock.sleep(1 / 30)
        assert not rig.tracker.read()["mouse"].lost
        assert abs(np.linalg.norm(rig.arm.read_state().wrist_pose.position[:2] - mouse) - 0.2) < 0.02
    _, exact = build_sim_rig(SimRigSettings(perception="model", tracker="exact"))
    assert exact.tracker.viewpoints_m.shape == (0, 3)  # nothing to keep clear of


def test_an_object_no_marker_fits_on_is_tracked_markerless():
    """A 2 cm cube takes no marker (its faces are under min_side_m / face_fill): the ArUco model cannot track
    it, so the markerless model does (``unmarked='markerless'``, the default), or nothing (``'lost'``)."""
    from hardware.scene import load_scene, resolve_scene
    from hardware.scene.schema import BoxObject

    base = load_scene(resolve_scene(None))
    cube = BoxObject(name="dice", mass=0.01, size=(0.02, 0.02, 0.02), pose=(0.05, 0.25, 0.0))
    scene = base.model_copy(update={"objects": [*base.objects, cube]})
    assert object_markers(cube, ArucoModelConfig()) == ()
    world, _ = build_sim_rig(SimRigSettings(perception="model", tracker="exact"), scene=scene)
    tracker = SimObjectTracker(world, TrackerNoiseConfig(model="aruco"), rng=np.random.default_rng(3))
    assert tracker.markerless_objects == ("dice",)
    with tracker:
        frame = tracker.read()
        assert not frame["dice"].lost
        assert np.linalg.norm(frame["dice"].pose.position[:2] - world.object_pose("dice").position[:2]) < 0.015
        assert not frame["book"].lost
    off = SimObjectTracker(world, TrackerNoiseConfig(model="aruco", aruco=ArucoModelConfig(unmarked="lost")),
                           rng=np.random.default_rng(3))
    assert off.markerless_objects == ()
    with off:
        assert off.read()["dice"].lost and not off.read()["book"].lost
    with pytest.raises(ConfigError, match="unmarked"):
        ArucoModelConfig(unmarked="guess")

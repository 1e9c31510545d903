"""The ArUco tracker on images rendered in the MuJoCo world with markers textured on the objects."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hardware.drivers.aruco import ArucoTracker, ArucoTrackerConfig, MarkerSpec, get_dictionary
from hardware.errors import ConfigError
from hardware.geometry import Pose2D
from hardware.scene import load_scene_text
from hardware.sim import SimClock, SimDepthCamera, SimWorld
from hardware.sim.config import CameraSpec
from hardware.sim.markers import MarkedWorldConfig, MarkerLayout, box_face_markers

SCENE = """
name: aruco
table: {size: [1.0, 0.8], friction: 0.5}
objects:
  - {name: block, shape: box, size: [0.12, 0.08, 0.05], mass: 0.3, pose: [0.05, 0.02, 30]}
  - {name: crate, shape: box, size: [0.10, 0.10, 0.06], mass: 0.3, pose: [-0.15, -0.15, -50]}
"""
CAMERAS = (CameraSpec("top", (0.0, -0.25, 0.6), (0.0, 0.0, 0.0)), CameraSpec("side", (0.5, 0.3, 0.4), (0.0, 0.0, 0.0)))
POS_TOL_M, YAW_TOL_RAD = 0.005, math.radians(2.0)


@pytest.fixture(scope="module")
def marked():
    scene = load_scene_text(SCENE, source="aruco.yaml")
    layout = MarkerLayout(box_face_markers("block", (0.12, 0.08, 0.05), 0, 0.04)
                          + box_face_markers("crate", (0.10, 0.10, 0.06), 10, 0.045))
    world = SimWorld(scene, MarkedWorldConfig(markers=layout, cameras=CAMERAS))
    cams = {n: SimDepthCamera(world, n) for n in ("top", "side")}
    for c in cams.values():
        c.connect()
    yield scene, layout, world, cams
    for c in cams.values():
        c.close()


def specs(layout, keep=None):
    out: dict[str, list[MarkerSpec]] = {}
    for p in layout.placements:
        if keep is None or p.marker_id in keep:
            out.setdefault(p.object, []).append(MarkerSpec(p.marker_id, p.size_m, p.pose_in_object))
    return {k: tuple(v) for k, v in out.items()}


def errors(world, tracked):
    true = world.object_pose(tracked.name)
    return (float(np.linalg.norm(tracked.pose.position - true.position)),
            abs(Pose2D(0, 0, true.yaw).yaw_error_to(Pose2D(0, 0, tracked.pose.yaw))))


@pytest.mark.render
def test_pose_within_5_mm_and_2_deg_from_two_cameras(marked):
    scene, layout, world, cams = marked
    cfg = ArucoTrackerConfig(specs(layout), rest_heights_m={o.name: o.rest_height() for o in scene.objects})
    with ArucoTracker(list(cams.values()), cfg, clock=SimClock(world)) as tracker:
        frame = tracker.read()
    assert frame.stamp_s == world.time
    for name in ("block", "crate"):
        assert not frame[name].lost
        d, yaw = errors(world, frame[name])
        assert d <= POS_TOL_M and yaw <= YAW_TOL_RAD, (name, d, math.degrees(yaw))


@pytest.mark.render
def test_any_single_visible_marker_is_enough(marked):
    scene, layout, world, cams = marked
    # block: only its +x side marker (id 1) is known; seen by the side camera alone
    cfg = ArucoTrackerConfig(specs(layout, keep={1}), rest_heights_m={"block": scene.objects[0].rest_height()})
    tracker = ArucoTracker([cams["side"]], cfg, clock=SimClock(world))
    tracker.connect()
    obs = tracker.detect(cams["side"].capture_color(), cams["side"])
    assert [o.marker_id for o in obs] == [1]
    d, yaw = errors(world, tracker.read()["block"])
    assert d <= POS_TOL_M and yaw <= YAW_TOL_RAD
    # without the rest height (free 6-D pose from PnP alone) the marker still locates the block roughly
    free = ArucoTracker([cams["top"]], ArucoTrackerConfig(specs(layout), planar=False), clock=SimClock(world))
    free.connect()
    d6, _ = errors(world, free.read()["crate"])
    assert d6 < 0.02


@pytest.mark.render
def test_lost_flag_keeps_the_last_pose(marked):
    scene, layout, world, cams = marked
    state = world.get_state()
    cfg = ArucoTrackerConfig(specs(layout), rest_heights_m={o.name: o.rest_height() for o in scene.objects})
    tracker = ArucoTracker([cams["top"]], cfg, clock=SimClock(world))
    tracker.connect()
    seen = tracker.read()["block"]
    world.set_object_pose("block", Pose2D(0.0, 3.0, 0.0))  # out of view
    world.advance(0.05)
    gone = tracker.read()["block"]
    assert gone.lost and gone.pose == seen.pose and gone.last_seen_s == seen.last_seen_s
    assert not tracker.read()["crate"].lost
    world.set_state(state)


def test_configuration_errors():
    with pytest.raises(ConfigError, match="id 3 is used by both 'a' and 'b'"):
        ArucoTrackerConfig({"a": (MarkerSpec(3, 0.04),), "b": (MarkerSpec(3, 0.04),)})
    with pytest.raises(ConfigError, match="unknown ArUco dictionary 'DICT_9X9'.*DICT_4X4_50"):
        get_dictionary("DICT_9X9")
    with pytest.raises(ConfigError, match="at least one camera"):
        ArucoTracker([], ArucoTrackerConfig({}))


@pytest.mark.render
def test_tracker_from_a_hardware_config_through_the_realsense_driver(marked, monkeypatch):
    """The configured path end to end: YAML -> RealSense driver (stand-in serving the render) -> ArUco."""
    import numpy as np

    from hardware.drivers import registry
    from hardware.drivers.build import _cameras, _tracker
    from hardware.drivers.clock import WallClock
    from hardware.drivers.config import load_hardware_config_text
    from hardware.drivers.standins.realsense import make_pyrealsense2

    scene, layout, world, cams = marked
    top = cams["top"]
    k, pose = top.intrinsics, top.camera_pose
    image = top.capture_color()
    rs = make_pyrealsense2({"42": lambda: (image, np.zeros(image.shape[:2], np.uint16))},
                           intrinsics={"42": (k.fx, k.fy, k.cx, k.cy)})
    markers = "\n".join(
        f"        - {{id: {p.marker_id}, size_m: {p.size_m}, pose_in_object: {{position_m: {p.pose_in_object.position.tolist()}, "
        f"quat_wxyz: {p.pose_in_object.quat.tolist()}}}}}" for p in layout.for_object("crate"))
    text = f"""\
name: render
arm: {{type: franka_fr3, address: x}}
hand: {{type: allegro_v4_can}}
cameras:
  - {{name: top, type: realsense, serial: "42", extrinsics: {{position_m: {pose.position.tolist()}, quat_wxyz: {pose.quat.tolist()}}}}}
tactile: {{type: tactile_usb}}
tracker:
  type: aruco
  cameras: [top]
  objects:
    - name: crate
      rest_height_m: {scene.objects[1].rest_height()}
      markers:
{markers}
"""
    cfg = load_hardware_config_text(text, "render.yaml")
    assert registry.DRIVERS[("camera", "realsense")]
    cameras = _cameras(cfg, {"pyrealsense2": rs})
    with _tracker(cfg, cameras, WallClock()) as tracker:
        crate = tracker.read()["crate"]
    d, yaw = errors(world, crate)
    assert not crate.lost and d <= POS_TOL_M and yaw <= YAW_TOL_RAD

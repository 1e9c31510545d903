import numpy as np
import pytest

from hardware.geometry import Pose3D
from hardware.sim import CameraNoiseConfig, SimSensorsConfig, build_sim

from .conftest import FINGERS_DOWN

pytestmark = pytest.mark.render


@pytest.fixture
def captures(small_scene):
    world, rig = build_sim(small_scene, sensors=SimSensorsConfig(camera=CameraNoiseConfig.ideal()))  # exact geometry
    world.teleport_wrist(Pose3D(np.array([-0.75, 0.0, 0.55]), FINGERS_DOWN))  # out of the way
    with rig:
        yield world, {name: cam.capture() for name, cam in rig.cameras.items()}


def test_table_top_deprojects_to_z0(captures):
    world, frames = captures
    sx, sy = world.scene.table.size
    for name, f in frames.items():
        k = f.intrinsics
        vv, uu = np.mgrid[0:k.height, 0:k.width]
        rays_cam = np.stack([(uu - k.cx) / k.fx, (vv - k.cy) / k.fy, np.ones_like(uu, float)], axis=-1)
        R, c = f.camera_pose.rotation, f.camera_pose.position
        rays = rays_cam @ R.T
        t = -c[2] / rays[..., 2]  # depth at which each pixel's ray meets z = 0
        hit = c + t[..., None] * rays
        on_table = (np.abs(hit[..., 0]) < sx / 2 - 0.02) & (np.abs(hit[..., 1]) < sy / 2 - 0.02) & (t > 0)
        table_px = on_table & (f.segmentation == 0) & (f.depth_m > 0)
        assert table_px.sum() > 1000, name
        pts = f.deproject(uu[table_px], vv[table_px])
        err = np.abs(pts[:, 2])
        assert np.median(err) < 0.5e-3, name
        assert np.mean(err < 2e-3) > 0.95, (name, np.percentile(err, [50, 95, 99]))


def test_segmentation_separates_objects(captures):
    world, frames = captures
    for k, obj_name in enumerate(world.object_names, start=1):
        obj = world.scene.object(obj_name)
        pose = world.object_pose(obj_name)
        lo, hi = obj.local_bounds()
        seen = 0
        for f in frames.values():
            mask = f.segmentation == k
            if mask.sum() < 50:
                continue
            assert f.labels[k] == obj_name
            pts = f.point_cloud(mask)
            local = pose.inverse().transform_points(pts)
            inside = np.all((local >= lo - 0.005) & (local <= hi + 0.005), axis=1)
            assert inside.mean() > 0.97, (obj_name, inside.mean())
            seen += 1
        assert seen >= 2, f"{obj_name} seen by {seen} cameras"
    # labels are disjoint: no pixel can carry two objects, and background is 0
    for f in frames.values():
        assert set(np.unique(f.segmentation)) <= {0, *range(1, len(world.object_names) + 1)}

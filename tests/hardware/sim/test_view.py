"""The view camera: renders the world for recordings without being one of the rig's cameras."""

import numpy as np
import pytest

from hardware.errors import ConfigError
from hardware.scene import load_default_scene
from hardware.sim import SimRigSettings, SimWorld, ViewCamera, build_sim_rig


@pytest.mark.render
def test_a_table_point_projects_onto_the_object_that_renders_there():
    world = SimWorld(load_default_scene())
    with ViewCamera(world, "elbow") as view:
        rgb = view.render().astype(int)
        top = world.object_pose("book").position + np.array([0.0, 0.0, 0.015])  # the book's top face
        uv, front = view.project(top[None])
    assert front[0]
    u, v = uv[0]
    r, g, b = rgb[int(round(v)), int(round(u))]
    assert b > 150 and r < 80 and g < 80  # the blue book, not the table around it


@pytest.mark.render
@pytest.mark.parametrize("camera", ["left", "right", "elbow"])
def test_no_black_band_across_the_top_of_a_camera_image(camera):
    world = SimWorld(load_default_scene())
    with ViewCamera(world, camera) as view:
        rgb = view.render()
    assert rgb[:40].max(axis=2).min() > 20  # every pixel of the top rows shows something (the floor)


def test_the_view_is_not_a_rig_camera_and_rendering_leaves_the_physics_alone():
    world, rig = build_sim_rig(SimRigSettings(perception="model"))
    before = world.get_state().physics.copy()
    with ViewCamera(world, "left", 160, 120) as view:
        assert view.render().shape == (120, 160, 3)
    assert rig.cameras == {}
    assert np.array_equal(world.get_state().physics, before)


def test_unknown_camera_and_oversized_view_are_refused():
    world = SimWorld(load_default_scene())
    with pytest.raises(ConfigError, match="no such camera.*elbow"):
        ViewCamera(world, "ceiling")
    with pytest.raises(ConfigError, match="offscreen buffer"):
        ViewCamera(world, "elbow", 4000, 3000)

"""Small scenes and worlds for the simulator tests (each test builds its own world: they are cheap)."""

from __future__ import annotations

import numpy as np
import pytest

from hardware import allegro
from hardware.geometry import Pose3D
from hardware.scene import load_scene_text
from hardware.sim import SimWorld, WorldConfig

SMALL_SCENE = """
name: small
table: {size: [1.0, 0.8], friction: 0.5}
objects:
  - {name: book, shape: box, size: [0.21, 0.15, 0.03], mass: 0.5, pose: [0.0, -0.15, 0], color: blue}
  - {name: can, shape: cylinder, size: [0.04, 0.10], mass: 0.3, pose: [0.15, 0.2, 0], color: red}
"""

HEAVY_SCENE = """
name: heavy
table: {size: [1.0, 0.8], friction: 0.8}
objects:
  - {name: block, shape: box, size: [0.30, 0.30, 0.05], mass: 50.0, pose: [0.0, 0.0, 0]}
"""

FINGERS_DOWN = np.array([0.0, 1.0, 0.0, 0.0])


@pytest.fixture
def small_scene():
    return load_scene_text(SMALL_SCENE, source="small.yaml")


@pytest.fixture
def heavy_scene():
    return load_scene_text(HEAVY_SCENE, source="heavy.yaml")


def straight_fingers_world(scene, **kw) -> SimWorld:
    """A world whose hand starts with straight fingers pointing down (easy to press with)."""
    return SimWorld(scene, WorldConfig(home_hand_rad=tuple(allegro.ZERO_POSE_RAD)), **kw)


def wrist_to_lowest_tip(world: SimWorld) -> float:
    """Vertical distance (m) from the wrist to the lowest fingertip cap centre, fingers down."""
    return float(world.wrist_pose().position[2] - world.tip_positions()[:, 2].min())


def place_above(world: SimWorld, x: float, y: float, clearance_m: float) -> float:
    """Teleport the fingers-down hand so the middle fingertip's cap is ``clearance_m`` above z = 0
    plus the cap radius, at (x, y) of the middle fingertip. Returns the wrist z."""
    world.teleport_wrist(Pose3D(np.array([x, y, 0.4]), FINGERS_DOWN))
    tip = world.tip_positions()[1]
    wrist = world.wrist_pose().position
    off = wrist - tip
    z = clearance_m + allegro.FINGERTIP_RADIUS_M + off[2]
    world.teleport_wrist(Pose3D(np.array([x + off[0], y + off[1], z]), FINGERS_DOWN))
    return z

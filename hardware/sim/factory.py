"""Assemble a simulated :class:`~hardware.rig.Rig` around a :class:`SimWorld`."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..rig import Rig
from .config import WorldConfig
from .devices import (
    SimArm,
    SimClock,
    SimDepthCamera,
    SimHand,
    SimObjectTracker,
    SimSensorsConfig,
    SimTactileSensor,
)
from .world import SimWorld

if TYPE_CHECKING:
    from ..scene import Scene


def make_sim_rig(world: SimWorld, sensors: SimSensorsConfig | None = None, cameras: bool = True) -> Rig:
    """All five roles on one world. Sensor noise streams are seeded from the world's seed."""
    sensors = sensors or SimSensorsConfig()
    seed = world.seed
    return Rig(
        arm=SimArm(world),
        hand=SimHand(world),
        tactile=SimTactileSensor(world, sensors.tactile, rng=np.random.default_rng([seed, 1])),
        tracker=SimObjectTracker(world, sensors.tracker, rng=np.random.default_rng([seed, 2])),
        clock=SimClock(world),
        cameras={c: SimDepthCamera(world, c) for c in world.camera_names} if cameras else {},
        mode="sim",
        scene=world.scene,
    )


def build_sim(scene: Scene, config: WorldConfig | None = None, sensors: SimSensorsConfig | None = None,
              seed: int = 0, cameras: bool = True) -> tuple[SimWorld, Rig]:
    """World and rig in one call."""
    world = SimWorld(scene, config, seed)
    return world, make_sim_rig(world, sensors, cameras)

"""The camera cloud of a synthesis episode: what the three depth cameras would give the contact policy.

The skill perceives the object before the hand comes near (:mod:`skills.dexmove.contact`), through the
rig's depth cameras with their errors. :class:`CameraClouds` renders the same for an episode: the object
at the episode's start pose in the unit's world, the hand parked out of every view, the three cameras
with :class:`~hardware.sim.CameraNoiseConfig` errors (seeded per episode), and the fusion of
:func:`dexmove.perception.object_point_cloud`. Stored beside the model cloud as ``point_cloud_camera``
(``SynthConfig.camera_clouds``), so the contact policy can train on the input it gets.
"""

from __future__ import annotations

import numpy as np

from hardware.errors import DeviceError
from hardware.geometry import Pose2D, Pose3D
from hardware.sim import CameraNoiseConfig, sim_cameras

from ..data.schema import POINT_CLOUD_SIZE
from ..perception import ObjectCloudConfig, SegmentationMasks, object_point_cloud
from .simulation import UnitWorld

__all__ = ["PARKED_WRIST", "CameraClouds"]

PARKED_WRIST = Pose3D(np.array([-0.75, 0.0, 0.55]), np.array([0.0, 1.0, 0.0, 0.0]))
"""Where the wrist waits while the cameras look (table frame, m): behind the table's near edge, fingers
down, out of the three default views."""


class CameraClouds:
    """Camera clouds in one unit's world (the cameras share one renderer, opened on first use; :meth:`close`
    when done)."""

    def __init__(self, uw: UnitWorld, noise: CameraNoiseConfig | None = None):
        self.uw = uw
        self.noise = noise or CameraNoiseConfig()
        self.cameras = list(sim_cameras(uw.world, self.noise).values())
        self._open = False

    def cloud(self, start: Pose2D, rng: np.random.Generator) -> np.ndarray | None:
        """(POINT_CLOUD_SIZE, 3) float32 fused cloud of the unit's object at rest at ``start`` (table frame,
        m); None when the cameras see too little of it (a tiny object, every mask missed)."""
        if not self._open:
            for cam in self.cameras:
                cam.connect()
            self._open = True
        uw = self.uw
        uw.place(start, PARKED_WRIST, np.zeros(len(uw.world.hand_qadr)))
        seeds = rng.integers(0, 2**31, len(self.cameras) + 1)
        for cam, s in zip(self.cameras, seeds, strict=False):
            cam.rng = np.random.default_rng(int(s))
        frames = {cam.name: cam.capture_geometry() for cam in self.cameras}
        try:
            got = object_point_cloud(frames, uw.name, SegmentationMasks(),
                                     ObjectCloudConfig(num_points=POINT_CLOUD_SIZE, seed=int(seeds[-1])))
        except DeviceError:
            return None
        return got.points

    def close(self) -> None:
        if self._open:
            for cam in self.cameras:
                cam.close()
            self._open = False

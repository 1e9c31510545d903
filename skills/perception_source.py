"""Where the skill's object point cloud comes from.

With depth cameras on the rig (always on hardware, by default in sim): the multi-view fusion of
:mod:`dexmove_app.perception` (masks, shape-from-silhouette, voxel grid, outlier removal, fixed N).
A rig without cameras (fast simulated runs, ``cameras=False``) falls back to points sampled on the
scene model of the object placed at its *tracked* pose - the same information a perfect camera gives.
"""

from __future__ import annotations

import numpy as np

from dexmove_app.data.schema import POINT_CLOUD_SIZE
from hardware.errors import ConfigError
from hardware.geometry import Pose2D
from hardware.rig import Rig

from .observation import Observation


def object_cloud(rig: Rig, name: str, obs: Observation, seed: int = 0,
                 num_points: int = POINT_CLOUD_SIZE) -> np.ndarray:
    """(num_points, 3) float32 object points in the table frame (m)."""
    if rig.cameras:
        from dexmove_app.perception import ObjectCloudConfig, perceive_object

        return perceive_object(rig, name, config=ObjectCloudConfig(num_points=num_points, seed=seed)).points
    if rig.scene is None:
        raise ConfigError("the rig has neither depth cameras nor a scene model: cannot perceive the object")
    from hardware.scene.surface import ObjectGeometry

    obj = rig.scene.object(name)
    pose = obs.obj_pose2d
    rng = np.random.default_rng([seed, 7])
    local = ObjectGeometry.of(obj).sample_surface(rng, num_points)
    xy = Pose2D(pose.x, pose.y, pose.yaw).transform_points(local[:, :2])
    z = local[:, 2] + obj.rest_height()
    return np.column_stack([xy, z]).astype(np.float32)

"""A camera for *watching* the simulated world: videos, GIFs and overlays, never the skills' perception.

:class:`ViewCamera` renders colour from one of the world's cameras straight from the MuJoCo data. It is
not a device of the :class:`~hardware.rig.Rig` (``rig.cameras`` stays as the rig was built), so a
recording cannot change what a skill perceives: :func:`skills.perception_source.object_cloud` switches to
the depth-camera fusion only when the rig has cameras. Rendering reads the data and writes nothing into
it, so a run with a recording is bit-for-bit the run without one.

:meth:`ViewCamera.project` maps table-frame points to pixels (OpenCV convention: u right, v down), for
overlays drawn on the frames.
"""

from __future__ import annotations

import math
import os

import mujoco
import numpy as np

from ..errors import ConfigError, DeviceError
from .world import SimWorld

__all__ = ["ViewCamera"]

class ViewCamera:
    """Colour frames of the world camera ``camera`` at ``width`` x ``height`` pixels (default: its own
    resolution), and the projection of table-frame points into them. A context manager; :meth:`close`
    frees the renderer."""

    def __init__(self, world: SimWorld, camera: str = "elbow", width: int | None = None, height: int | None = None):
        if camera not in world.camera_names:
            raise ConfigError(f"camera {camera!r}: no such camera in the world; cameras: {list(world.camera_names)}")
        self.world = world
        self.camera = camera
        m = world.model
        self._cam_id = int(m.camera(camera).id)
        native_w, native_h = (int(v) for v in m.cam_resolution[self._cam_id])
        self.width, self.height = int(width or native_w), int(height or native_h)
        if not (16 <= self.width <= m.vis.global_.offwidth and 16 <= self.height <= m.vis.global_.offheight):
            raise ConfigError(f"view {self.width}x{self.height} px: must be at least 16x16 and at most the "
                              f"offscreen buffer {m.vis.global_.offwidth}x{m.vis.global_.offheight}")
        fovy = math.radians(float(m.cam_fovy[self._cam_id]))
        self.focal_px = 0.5 * self.height / math.tan(0.5 * fovy)
        """Focal length (px), the same horizontally and vertically (square pixels)."""
        try:
            self._renderer: mujoco.Renderer | None = mujoco.Renderer(m, self.height, self.width)
        except Exception as e:  # noqa: BLE001 - MuJoCo raises FatalError/RuntimeError/AttributeError here
            raise DeviceError(f"view camera {camera!r}: offscreen rendering failed ({type(e).__name__}: {e}); "
                              f"MUJOCO_GL={os.environ.get('MUJOCO_GL', '<unset>')}: see `dexmove doctor`") from e

    def render(self) -> np.ndarray:
        """(H, W, 3) uint8 RGB of the world as it is now."""
        if self._renderer is None:
            raise DeviceError(f"view camera {self.camera!r} is closed")
        self._renderer.update_scene(self.world.data, self._cam_id)
        return self._renderer.render().copy()

    def project(self, points_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixels (N, 2) float (u, v) of table-frame points (N, 3) m, and (N,) whether each lies in front of
        the camera."""
        R, t = self.world.camera_frame(self.camera)
        p = (np.asarray(points_m, float).reshape(-1, 3) - t) @ R
        z = p[:, 2]
        front = z > 1e-6
        zs = np.where(front, z, 1.0)
        uv = np.column_stack([self.focal_px * p[:, 0] / zs + (self.width - 1) / 2.0,
                              self.focal_px * p[:, 1] / zs + (self.height - 1) / 2.0])
        return uv, front

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __enter__(self) -> ViewCamera:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

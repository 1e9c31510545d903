"""Offscreen rendering backend selection for MuJoCo.

MuJoCo picks the OpenGL backend of ``mujoco.Renderer`` from ``MUJOCO_GL`` when it is first imported.
:func:`ensure_backend` sets the headless default ``egl`` before that happens unless the user chose
one (``osmesa`` is the software fallback: ``MUJOCO_GL=osmesa``). The interactive viewer
(``mujoco.viewer``) opens its own window and does not depend on this setting.
"""

from __future__ import annotations

import os
import sys
from typing import TYPE_CHECKING

import numpy as np

from ..errors import DeviceError

if TYPE_CHECKING:
    import mujoco

    from ..types import PixelBox

HEADLESS_BACKENDS = ("egl", "osmesa")
DEFAULT_BACKEND = "egl"


def ensure_backend() -> str:
    """On Linux, set ``MUJOCO_GL`` to :data:`DEFAULT_BACKEND` if unset and mujoco is not imported yet
    (elsewhere MuJoCo's platform default, e.g. CGL on macOS, already renders offscreen); return it."""
    if "MUJOCO_GL" not in os.environ and "mujoco" not in sys.modules and sys.platform.startswith("linux"):
        os.environ["MUJOCO_GL"] = DEFAULT_BACKEND
    return os.environ.get("MUJOCO_GL", "")


class SharedRenderer:
    """One offscreen ``mujoco.Renderer`` (one GL context) shared by the cameras of one model that have the
    same resolution: each camera renders its own view through it in turn. Opened by the first user,
    closed with the last."""

    def __init__(self, model: mujoco.MjModel, height: int, width: int):
        self.model, self.height, self.width = model, height, width
        self._renderer: mujoco.Renderer | None = None
        self._users = 0

    def acquire(self, user: str) -> mujoco.Renderer:
        """The renderer, created on first use; ``user`` names the camera in the error when it cannot be."""
        if self._renderer is None:
            import mujoco  # lazy: the backend must be chosen (ensure_backend) before mujoco is imported

            try:
                self._renderer = mujoco.Renderer(self.model, self.height, self.width)
            except Exception as e:  # noqa: BLE001 - MuJoCo raises FatalError/RuntimeError/AttributeError here
                raise DeviceError(
                    f"camera {user!r}: offscreen rendering failed ({type(e).__name__}: {e}). "
                    f"MUJOCO_GL={os.environ.get('MUJOCO_GL', '<unset>')}; set MUJOCO_GL=egl (or osmesa) before "
                    "mujoco is first imported, install libegl1 / libosmesa6, and see `dexmove doctor`"
                ) from e
        self._users += 1
        return self._renderer

    def release(self) -> None:
        """One user fewer; the last one closes the renderer."""
        self._users = max(0, self._users - 1)
        if self._users == 0 and self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def depth_and_segmentation(renderer: mujoco.Renderer, model: mujoco.MjModel,
                           roi: PixelBox | None = None) -> tuple[np.ndarray, np.ndarray]:
    """One render pass for both: metric depth (H, W) float32 (m along the optical axis) and segmentation
    (H, W, 2) int32 (object id, object type; -1 background), the same arrays ``mujoco.Renderer`` gives
    with its depth and its segmentation mode, which render the scene twice (its depth mode already draws
    the segmentation colours). With ``roi`` only that box is read back (the costly part of a software
    renderer) and the arrays are the box's, (v1 - v0, u1 - u0). Reads the renderer's context directly;
    where a MuJoCo version lacks what it reads, the two passes of the public API are used instead."""
    import mujoco  # lazy: the backend must be chosen (ensure_backend) before mujoco is imported

    try:
        full, ctx, scene, gl = renderer._rect, renderer._mjr_context, renderer._scene, renderer._gl_context
    except AttributeError:
        depth, seg = _two_passes(renderer)
        return (depth, seg) if roi is None else (depth[roi[1]:roi[3], roi[0]:roi[2]], seg[roi[1]:roi[3], roi[0]:roi[2]])
    u0, v0, u1, v1 = roi if roi is not None else (0, 0, renderer.width, renderer.height)
    h, w = v1 - v0, u1 - u0
    rect = full if roi is None else mujoco.MjrRect(u0, renderer.height - v1, w, h)  # GL rows count from the bottom
    flags = scene.flags.copy()
    try:
        scene.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = True
        scene.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = True
        if gl:
            gl.make_current()
        rgb = np.empty((h, w, 3), np.uint8)
        raw = np.empty((h, w), np.float32)
        mujoco.mjr_render(full, scene, ctx)
        mujoco.mjr_readPixels(rgb, raw, rect, ctx)
    finally:
        np.copyto(scene.flags, flags)
    extent = model.stat.extent
    znear, zfar = np.float32(model.vis.map.znear * extent), np.float32(model.vis.map.zfar * extent)
    c = np.float32(-0.5) * (-(zfar + znear) / (zfar - znear)) - np.float32(0.5)  # reversed-Z perspective
    d = np.float32(-0.5) * (-(np.float32(2) * zfar * znear) / (zfar - znear))
    depth = (d / (raw.astype(np.float64) + c)).astype(np.float32)
    segid = rgb[..., 0].astype(np.uint32) + rgb[..., 1].astype(np.uint32) * 256 + rgb[..., 2].astype(np.uint32) * 65536
    table = np.full((scene.ngeom + 1, 2), -1, np.int32)
    for g in scene.geoms[: scene.ngeom]:
        if g.segid != -1:
            table[g.segid + 1] = (g.objid, g.objtype)
    seg = table[segid]
    if gl:  # offscreen (EGL, OSMesa) images come out upside down
        depth, seg = np.flipud(depth), np.flipud(seg)
    return np.ascontiguousarray(depth), np.ascontiguousarray(seg)


def _two_passes(renderer: mujoco.Renderer) -> tuple[np.ndarray, np.ndarray]:
    renderer.enable_depth_rendering()
    depth = renderer.render().astype(np.float32)
    renderer.enable_segmentation_rendering()
    seg = renderer.render()
    renderer.disable_segmentation_rendering()
    return depth, seg

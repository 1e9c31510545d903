"""ArUco markers textured on the simulated objects, for testing the marker tracker on rendered images.

A :class:`MarkerLayout` lists marker placements (object, id, size of the black square, T_object_marker in
the marker-frame convention of :mod:`hardware.drivers.aruco`). Building a world with
:class:`MarkedWorldConfig` (a :class:`~hardware.sim.config.WorldConfig` with a ``markers`` field) adds, per
placement, a thin visual plate (no collision, negligible mass) on the object's face, textured with the
marker image and a white quiet zone; :func:`box_face_markers` places one marker on each face of a box.
Because the true object pose is known in the simulator, rendered images test the tracker end to end.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import mujoco
import numpy as np

from ..geometry import Pose3D, mat_to_quat
from .config import WorldConfig, object_body_name

PLATE_THICKNESS_M = 0.0005
QUIET_ZONE = 0.25
"""White margin around the black square on each side, as a fraction of the square's side."""
TEXTURE_PX = 240


@dataclass(frozen=True)
class MarkerPlacement:
    object: str
    marker_id: int
    size_m: float
    pose_in_object: Pose3D
    """T_object_marker: marker centre on the face, z out of the face."""


@dataclass(frozen=True)
class MarkerLayout:
    placements: tuple[MarkerPlacement, ...]
    dictionary: str = "DICT_4X4_50"

    def for_object(self, name: str) -> tuple[MarkerPlacement, ...]:
        return tuple(p for p in self.placements if p.object == name)


@dataclass(frozen=True)
class MarkedWorldConfig(WorldConfig):
    """A world config whose build also textures ``markers`` on the objects (see the module docstring)."""

    markers: MarkerLayout | None = None


_FACES = {  # face -> (normal, marker x axis) in the object frame
    "top": ((0, 0, 1), (1, 0, 0)),
    "+x": ((1, 0, 0), (0, 1, 0)),
    "-x": ((-1, 0, 0), (0, -1, 0)),
    "+y": ((0, 1, 0), (-1, 0, 0)),
    "-y": ((0, -1, 0), (1, 0, 0)),
}


def box_face_markers(obj: str, size_m: tuple[float, float, float], first_id: int, marker_size_m: float,
                     faces: tuple[str, ...] = ("top", "+x", "-x", "+y", "-y")) -> tuple[MarkerPlacement, ...]:
    """One marker centred on each listed face of a box of full size ``size_m`` (object origin at its centre)."""
    half = np.asarray(size_m, float) / 2
    out = []
    for k, face in enumerate(faces):
        n, x = (np.asarray(v, float) for v in _FACES[face])
        y = np.cross(n, x)
        R = np.stack([x, y, n], axis=1)
        out.append(MarkerPlacement(obj, first_id + k, marker_size_m, Pose3D(n * float(half @ np.abs(n)), mat_to_quat(R))))
    return tuple(out)


def marker_image(dictionary: str, marker_id: int, px: int = TEXTURE_PX) -> np.ndarray:
    """(px, px, 3) uint8 RGB: the marker's black square with a white quiet zone of :data:`QUIET_ZONE`."""
    d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dictionary))
    inner = int(round(px / (1 + 2 * QUIET_ZONE)))
    img = np.full((px, px), 255, np.uint8)
    off = (px - inner) // 2
    img[off:off + inner, off:off + inner] = cv2.aruco.generateImageMarker(d, marker_id, inner)
    return np.repeat(img[:, :, None], 3, axis=2)


def _plate_mesh(side_m: float) -> tuple[list[float], list[int], list[float]]:
    """A thin square plate in the marker frame (bottom on z = 0): vertices, faces, texture coordinates."""
    h, t = side_m / 2, PLATE_THICKNESS_M
    xy = [(-h, h), (h, h), (h, -h), (-h, -h)]  # TL, TR, BR, BL as seen from +z
    uv = [(0, 0), (1, 0), (1, 1), (0, 1)]  # image row 0 (the marker's top) at +y
    verts = [(x, y, t) for x, y in xy] + [(x, y, 0.0) for x, y in xy]
    tex = uv + uv
    faces = [0, 3, 2, 0, 2, 1,  # top, counter-clockwise seen from +z
             4, 5, 6, 4, 6, 7,  # bottom
             0, 1, 5, 0, 5, 4, 1, 2, 6, 1, 6, 5, 2, 3, 7, 2, 7, 6, 3, 0, 4, 3, 4, 7]
    return [c for v in verts for c in v], faces, [c for t_ in tex for c in t_]


def add_marker_plates(spec: mujoco.MjSpec, layout: MarkerLayout) -> None:
    """Add a textured plate per placement to the object bodies of ``spec`` (called by the world builder)."""
    for p in layout.placements:
        body = spec.body(object_body_name(p.object))
        if body is None:
            raise ValueError(f"marker {p.marker_id}: no object {p.object!r} in the scene")
        tag = f"aruco_{p.marker_id}"
        img = marker_image(layout.dictionary, p.marker_id)
        tex = spec.add_texture(name=f"{tag}_tex", type=mujoco.mjtTexture.mjTEXTURE_2D, width=img.shape[1],
                               height=img.shape[0], nchannel=3)
        tex.data = img.tobytes()
        mat = spec.add_material(name=f"{tag}_mat", specular=0.0, shininess=0.0, reflectance=0.0)
        textures = [""] * int(mujoco.mjtTextureRole.mjNTEXROLE)
        textures[int(mujoco.mjtTextureRole.mjTEXROLE_RGB)] = tex.name
        mat.textures = textures
        verts, faces, uv = _plate_mesh(p.size_m * (1 + 2 * QUIET_ZONE))
        spec.add_mesh(name=f"{tag}_mesh", uservert=verts, userface=faces, usertexcoord=uv)
        body.add_geom(name=f"{tag}_plate", type=mujoco.mjtGeom.mjGEOM_MESH, meshname=f"{tag}_mesh",
                      material=f"{tag}_mat", pos=list(p.pose_in_object.position), quat=list(p.pose_in_object.quat),
                      contype=0, conaffinity=0, mass=1e-6)

"""Regenerate the OBJ meshes shipped with the scenes: ``python -m hardware.scene.make_meshes``.

* ``hardware/scene/data/meshes/mouse.obj``: a smooth, convex computer mouse, 0.115 x 0.062 x 0.038 m
  (length along x, front towards +x), origin at the centre of its bounding box.
* ``hardware/scene/data/meshes/{triangle,pentagon,hexagon}_prism.obj``: regular prisms for the
  ``unseen`` scene (shapes trajectory synthesis never produces: it draws boxes, cylinders, brick stacks
  and the default scene's objects), axis through the origin (the circumcentre), mid-height.
* ``examples/scenes/meshes/mug.obj``: a mug with a handle (non-convex, closed surfaces), body
  diameter 0.08 m, height 0.10 m, handle towards +x, origin on the body axis at mid-height.

Deterministic; every file stays well under 100 kB.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import trimesh

from .meshes import write_obj

__all__ = ["PRISMS", "make_mouse", "make_mug", "make_prism", "main"]

MOUSE_SIZE_M = (0.115, 0.062, 0.038)  # length x, width y, height z
MOUSE_PEAK_U = -0.25  # where the back is highest, as a fraction of the half length (-1 = rear)

MUG_RADIUS_M = 0.04
MUG_HEIGHT_M = 0.10
MUG_WALL_M = 0.004
MUG_BOTTOM_M = 0.006
MUG_SECTIONS = 40
HANDLE_ARC_RADIUS_M = 0.03  # radius of the handle's centre line
HANDLE_TUBE_RADIUS_M = 0.006
HANDLE_HALF_ANGLE_DEG = 80.0

DATA_DIR = Path(__file__).resolve().parent / "data" / "meshes"
EXAMPLES_DIR = Path(__file__).resolve().parents[2] / "examples" / "scenes" / "meshes"


def _mouse_point(up: float, v: float, z: float) -> tuple[float, float, float]:
    """Dome parameters (up, v in [-1, 1]) -> a point (m); the dome's peak (up = 0) sits at MOUSE_PEAK_U."""
    length, width, _ = MOUSE_SIZE_M
    u = MOUSE_PEAK_U + up * ((1.0 - MOUSE_PEAK_U) if up > 0 else (1.0 + MOUSE_PEAK_U))
    taper = 1.0 - 0.18 * (u + 1.0) / 2.0  # the front is 18 % narrower than the back
    return (u * length / 2.0, v * taper * width / 2.0, z)


def make_mouse(n_u: int = 28, n_v: int = 14) -> trimesh.Trimesh:
    """Convex hull of a superelliptic dome: flat bottom, narrower front, highest point behind the middle."""
    height = MOUSE_SIZE_M[2]
    points = []
    for up in np.linspace(-1.0, 1.0, n_u):
        for v in np.linspace(-1.0, 1.0, n_v):
            r = (abs(up) ** 2.5 + abs(v) ** 2.5) ** (1.0 / 2.5)
            if r > 1.0:
                continue
            points.append(_mouse_point(up, v, height * (1.0 - r**2.5) ** 0.45))
            if r > 1e-9:  # the same ray also reaches the outline, on the table
                points.append(_mouse_point(up / r, v / r, 0.0))
    hull = trimesh.Trimesh(np.array(points)).convex_hull
    lo, hi = hull.bounds
    vertices = (hull.vertices - (lo + hi) / 2.0) * (np.array(MOUSE_SIZE_M) / (hi - lo))
    # Hull again after rounding to the digits the OBJ keeps, so the file is exactly convex.
    return trimesh.Trimesh(np.round(vertices, 6)).convex_hull


def _mug_body() -> trimesh.Trimesh:
    r_out, r_in = MUG_RADIUS_M, MUG_RADIUS_M - MUG_WALL_M
    profile = np.array(
        [[0.0, 0.0], [r_out, 0.0], [r_out, MUG_HEIGHT_M], [r_in, MUG_HEIGHT_M], [r_in, MUG_BOTTOM_M],
         [0.0, MUG_BOTTOM_M]]
    )
    body = trimesh.creation.revolve(profile, sections=MUG_SECTIONS)
    body.apply_translation([0.0, 0.0, -MUG_HEIGHT_M / 2.0])
    return body


def _mug_handle(n_arc: int = 18, n_ring: int = 10) -> trimesh.Trimesh:
    """A capped half-torus in the x-z plane whose ends sink into the mug's wall."""
    end_x = MUG_RADIUS_M - MUG_WALL_M / 2.0
    half = np.radians(HANDLE_HALF_ANGLE_DEG)
    cx = end_x - HANDLE_ARC_RADIUS_M * np.cos(half)
    thetas = np.linspace(-half, half, n_arc)
    phis = np.linspace(0.0, 2.0 * np.pi, n_ring, endpoint=False)
    verts = []
    for t in thetas:
        for p in phis:
            rad = HANDLE_ARC_RADIUS_M + HANDLE_TUBE_RADIUS_M * np.cos(p)
            verts.append((cx + rad * np.cos(t), HANDLE_TUBE_RADIUS_M * np.sin(p), rad * np.sin(t)))
    faces = []
    for i in range(n_arc - 1):
        for j in range(n_ring):
            a, b = i * n_ring + j, i * n_ring + (j + 1) % n_ring
            c, d = a + n_ring, b + n_ring
            faces += [(a, b, d), (a, d, c)]
    for i, t in ((0, thetas[0]), (n_arc - 1, thetas[-1])):  # end caps
        centre = len(verts)
        verts.append((cx + HANDLE_ARC_RADIUS_M * np.cos(t), 0.0, HANDLE_ARC_RADIUS_M * np.sin(t)))
        for j in range(n_ring):
            faces.append((centre, i * n_ring + (j + 1) % n_ring, i * n_ring + j))
    handle = trimesh.Trimesh(np.array(verts), np.array(faces))
    trimesh.repair.fix_normals(handle)
    return handle


def make_mug() -> trimesh.Trimesh:
    """Mug body (revolved profile) plus handle; two closed surfaces, the handle's ends in the wall."""
    mug = trimesh.util.concatenate([_mug_body(), _mug_handle()])
    return mug


PRISMS = {"triangle_prism": (3, 0.055, 0.05), "pentagon_prism": (5, 0.05, 0.045), "hexagon_prism": (6, 0.045, 0.06)}
"""File stem -> (sides, circumradius m, height m)."""


def make_prism(sides: int, radius_m: float, height_m: float) -> trimesh.Trimesh:
    """A regular ``sides``-gon prism, axis along z, centred on the origin."""
    return trimesh.creation.cylinder(radius=radius_m, height=height_m, sections=sides)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data-dir", type=Path, default=DATA_DIR, help="where mouse.obj goes")
    parser.add_argument("--examples-dir", type=Path, default=EXAMPLES_DIR, help="where mug.obj goes")
    args = parser.parse_args(argv)
    jobs = [(make_mouse(), args.data_dir / "mouse.obj"), (make_mug(), args.examples_dir / "mug.obj")]
    jobs += [(make_prism(*spec), args.data_dir / f"{stem}.obj") for stem, spec in PRISMS.items()]
    for mesh, path in jobs:
        size = write_obj(mesh.vertices, mesh.faces, path)
        extent = mesh.bounds[1] - mesh.bounds[0]
        print(f"wrote {path} ({size / 1024:.1f} kB, {len(mesh.vertices)} vertices, extent {extent.round(4)} m)")


if __name__ == "__main__":
    main()

"""Mesh objects: convex hull vs. CoACD decomposition, caching, the shipped OBJ files."""

from __future__ import annotations

import sys

import numpy as np
import pytest
import trimesh

from hardware.errors import SceneError
from hardware.scene import MeshObject, load_default_scene, make_meshes, meshes

from .conftest import MUG


def mug(**kw) -> MeshObject:
    return MeshObject(**{"name": "mug", "mass": 0.3, "mesh": str(MUG), "pose": (0.0, 0.0, 0.0), **kw})


def test_hull_is_one_convex_piece():
    (piece,) = mug().convex_pieces()
    vertices, faces = piece
    assert vertices.ndim == 2 and vertices.shape[1] == 3 and faces.shape[1] == 3
    hull = trimesh.Trimesh(vertices, faces)
    assert hull.is_convex and hull.is_watertight
    np.testing.assert_allclose(hull.bounds, np.stack(mug().local_bounds()), atol=1e-9)


def test_hull_follows_scale():
    (piece,) = mug(scale=(2.0, 1.0, 1.0)).convex_pieces()
    np.testing.assert_allclose(np.ptp(piece[0], axis=0), np.ptp(mug().convex_pieces()[0][0], axis=0) * [2, 1, 1])


def test_decompose_splits_the_mug_into_convex_pieces():
    obj = mug(collision="decompose", decompose_threshold=0.1)
    pieces = obj.convex_pieces()
    assert 1 < len(pieces) <= meshes.MAX_DECOMPOSE_PIECES
    lo, hi = obj.local_bounds()
    for vertices, faces in pieces:
        assert faces.max() < len(vertices)
        assert np.all(vertices >= lo - 0.01) and np.all(vertices <= hi + 0.01)
    assert obj.convex_pieces()[0][0] is pieces[0][0]  # cached


def test_missing_coacd_says_how_to_install_it(monkeypatch):
    meshes.clear_mesh_cache()
    monkeypatch.setitem(sys.modules, "coacd", None)  # makes `import coacd` fail
    with pytest.raises(SceneError, match="pip install coacd"):
        mug(collision="decompose", decompose_threshold=0.5).convex_pieces()
    meshes.clear_mesh_cache()


def test_cached_arrays_are_read_only():
    vertices, _ = mug().mesh_arrays()
    assert mug().mesh_arrays()[0] is vertices
    with pytest.raises(ValueError):
        vertices[0, 0] = 1.0


def test_mug_is_a_closed_non_convex_mug():
    mesh = trimesh.load(MUG, force="mesh")
    assert mesh.is_watertight
    assert mesh.volume < 0.5 * mesh.convex_hull.volume  # hollow, with a handle
    extent = mesh.bounds[1] - mesh.bounds[0]
    assert extent[1] == pytest.approx(0.08, abs=1e-6) and extent[2] == pytest.approx(0.10, abs=1e-6)


def test_shipped_meshes_are_small_and_regenerate_identically(tmp_path):
    make_meshes.main(["--data-dir", str(tmp_path / "data"), "--examples-dir", str(tmp_path / "examples")])
    mouse = load_default_scene().object("mouse").resolved_mesh_path
    for shipped, fresh in ((mouse, tmp_path / "data" / "mouse.obj"), (MUG, tmp_path / "examples" / "mug.obj")):
        assert shipped.stat().st_size < 100_000
        assert fresh.read_bytes() == shipped.read_bytes()
    assert trimesh.load(mouse, force="mesh").is_convex

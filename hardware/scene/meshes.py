"""Mesh files for ``shape: mesh`` objects: loading, scaling and convex collision pieces, cached.

Meshes are loaded with trimesh. A mesh is keyed by its resolved path, modification time, size and
scale, so editing the file on disk invalidates the cache. Returned arrays are read-only views of the
cache: copy them before editing.
"""

from __future__ import annotations

import errno
import functools
import os
import stat
from pathlib import Path
from typing import Literal

import numpy as np

from ..errors import SceneError
from .polygon import convex_hull_2d

__all__ = ["CollisionMode", "MAX_MESH_BYTES", "load_mesh_arrays", "mesh_outline", "mesh_path_problem", "convex_pieces",
           "clear_mesh_cache", "write_obj"]

CollisionMode = Literal["hull", "decompose"]

#: Most convex pieces one decomposition may produce (each becomes one MuJoCo geom).
MAX_DECOMPOSE_PIECES = 16
#: CoACD search settings: a coarser search than CoACD's defaults, a few seconds per mesh instead of
#: a minute. Manifold preprocessing (remeshing) only runs for meshes that are not watertight.
COACD_OPTIONS = {"resolution": 1000, "mcts_nodes": 10, "mcts_iterations": 50, "mcts_max_depth": 3}


#: Largest mesh file read (bytes): 64 MiB, far above a scanned household object at full resolution.
MAX_MESH_BYTES = 64 << 20


def mesh_path_problem(path: Path) -> str | None:
    """What keeps ``path`` from being a mesh file to read (not found, a directory, a symbolic-link loop,
    not a regular file, too large), or None."""
    try:
        st = os.stat(path)
    except ValueError:  # an embedded NUL character
        return f"mesh file {str(path)!r} is not a valid path"
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            return f"mesh file {path}: symbolic link loop, the path never reaches a file"
        if exc.errno in (errno.ENOENT, errno.ENOTDIR):
            return f"mesh file not found: {path}"
        return f"mesh file {path} cannot be read: {exc.strerror or exc}"
    if stat.S_ISDIR(st.st_mode):
        return f"mesh file {path} is a directory, not a mesh file"
    if not stat.S_ISREG(st.st_mode):
        return f"mesh file {path} is not a regular file (a device, pipe or socket)"
    if st.st_size > MAX_MESH_BYTES:
        return f"mesh file {path} is {st.st_size} bytes; at most {MAX_MESH_BYTES >> 20} MiB are read"
    return None


def _file_key(path: Path) -> tuple[str, int, int]:
    problem = mesh_path_problem(path)
    if problem is not None:
        raise SceneError(str(path), [problem])
    st = path.stat()
    return (str(path), st.st_mtime_ns, st.st_size)


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


@functools.lru_cache(maxsize=64)
def _load(key: tuple[str, int, int], scale: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    import trimesh  # lazy: trimesh loads only for meshes

    path = key[0]
    try:
        mesh = trimesh.load(path, force="mesh", process=False)  # raw, so that NaN vertices are seen, not dropped
    except Exception as exc:  # trimesh raises many types for bad files
        raise SceneError(path, [f"mesh file {path} could not be parsed: {exc}"]) from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise SceneError(path, [f"mesh file {path} contains no triangles"])
    raw = np.asarray(mesh.vertices, dtype=float)
    bad = np.flatnonzero(~np.isfinite(raw).all(axis=1))
    if bad.size:
        raise SceneError(path, [f"mesh file {path}: {bad.size} of its vertices are not finite numbers (the first: vertex "
                                f"{int(bad[0]) + 1}: {raw[bad[0]].tolist()}); fix or re-export the mesh"])
    mesh.process()  # what trimesh.load does by default: merge duplicate vertices
    vertices = np.asarray(mesh.vertices, dtype=float) * np.asarray(scale, dtype=float)
    if not np.isfinite(vertices).all():
        raise SceneError(path, [f"mesh file {path}: its vertices times scale {list(scale)} are not finite numbers"])
    return _readonly(vertices), _readonly(np.asarray(mesh.faces, dtype=np.int64))


def load_mesh_arrays(path: Path, scale: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (N, 3) in metres after ``scale`` and faces (M, 3) int of the mesh file at ``path``."""
    return _load(_file_key(Path(path)), tuple(float(s) for s in scale))


@functools.lru_cache(maxsize=64)
def _outline(key: tuple[str, int, int], scale: tuple[float, float, float]) -> np.ndarray:
    return _readonly(convex_hull_2d(_load(key, scale)[0][:, :2]))


def mesh_outline(path: Path, scale: tuple[float, float, float]) -> np.ndarray:
    """Convex outline (K, 2) CCW of the scaled mesh seen from above, in its own frame, m."""
    return _outline(_file_key(Path(path)), tuple(float(s) for s in scale))


@functools.lru_cache(maxsize=64)
def _pieces(
    key: tuple[str, int, int], scale: tuple[float, float, float], collision: CollisionMode, threshold: float
) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
    import trimesh  # lazy: trimesh loads only for meshes

    vertices, faces = _load(key, scale)
    if collision == "hull":
        hull = trimesh.Trimesh(vertices, faces, process=False).convex_hull
        return ((_readonly(np.asarray(hull.vertices, dtype=float)), _readonly(np.asarray(hull.faces))),)
    try:
        import coacd  # lazy: optional, only for collision: decompose
    except ImportError:
        raise SceneError(
            key[0], ["collision: decompose needs the coacd package; install it with `pip install coacd`"]
        ) from None
    coacd.set_log_level("error")
    watertight = trimesh.Trimesh(vertices, faces, process=False).is_watertight
    parts = coacd.run_coacd(
        coacd.Mesh(np.array(vertices), np.array(faces, dtype=np.int32)),
        threshold=threshold,
        max_convex_hull=MAX_DECOMPOSE_PIECES,
        preprocess_mode="off" if watertight else "on",
        seed=0,
        **COACD_OPTIONS,
    )
    return tuple(
        (_readonly(np.asarray(v, dtype=float)), _readonly(np.asarray(f, dtype=np.int64))) for v, f in parts
    )


def convex_pieces(
    path: Path, scale: tuple[float, float, float], collision: CollisionMode = "hull", threshold: float = 0.05
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Convex collision pieces of a mesh file: ``[(vertices (N, 3) m, faces (M, 3) int), ...]``.

    ``hull``: one piece, the convex hull. ``decompose``: an approximate convex decomposition by CoACD
    with concavity ``threshold`` (0.01 fine .. 1 coarse); deterministic (fixed seed).
    """
    return list(_pieces(_file_key(Path(path)), tuple(float(s) for s in scale), collision, float(threshold)))


def clear_mesh_cache() -> None:
    """Forget every loaded mesh and decomposition."""
    _load.cache_clear()
    _outline.cache_clear()
    _pieces.cache_clear()


def write_obj(vertices: np.ndarray, faces: np.ndarray, path: Path) -> int:
    """Write a compact OBJ (positions and faces only, 6 significant decimals); returns its size in bytes."""
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in np.asarray(vertices, dtype=float)]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in np.asarray(faces, dtype=int)]
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    return path.stat().st_size

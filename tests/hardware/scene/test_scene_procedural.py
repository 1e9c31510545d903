"""Procedural scenes: seeded, non-overlapping, on the table, covering every family."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from pydantic import ValidationError

from hardware.errors import SceneError
from hardware.scene import MeshObject, ProceduralConfig, random_object, random_scene
from hardware.scene.polygon import circle_polygon, convex_hull_2d, overlap_depth, polygon_distance, rectangle


def test_same_seed_same_scene(tmp_path):
    a = random_scene(7, 10, mesh_dir=tmp_path / "a")
    b = random_scene(7, 10, mesh_dir=tmp_path / "b")
    assert [o.model_dump(exclude={"mesh"}) for o in a.objects] == [o.model_dump(exclude={"mesh"}) for o in b.objects]
    meshes_a = [o.resolved_mesh_path.read_bytes() for o in a.objects if isinstance(o, MeshObject)]
    meshes_b = [o.resolved_mesh_path.read_bytes() for o in b.objects if isinstance(o, MeshObject)]
    assert meshes_a and meshes_a == meshes_b
    assert random_scene(8, 10, mesh_dir=tmp_path / "a").objects != a.objects


@pytest.mark.parametrize("seed", range(5))
def test_objects_are_apart_and_on_the_table(seed, tmp_path):
    scene = random_scene(seed, 12, table_size=(1.0, 0.8), mesh_dir=tmp_path)
    assert len(scene.objects) == 12 and scene.name == f"procedural_{seed}"
    prints = [o.footprint() for o in scene.objects]
    for fp in prints:
        assert np.all(np.abs(fp) <= [0.5, 0.4])
    for i in range(len(prints)):
        for j in range(i + 1, len(prints)):
            assert polygon_distance(prints[i], prints[j]) >= 0.01 - 1e-6


def test_keep_out_areas_stay_free():
    hand_area = rectangle((-0.35, 0.0), (0.3, 0.4))
    scene = random_scene(2, 10, keep_out=[hand_area])
    assert all(polygon_distance(o.footprint(), hand_area) >= 0.01 - 1e-6 for o in scene.objects)


def _inside(point: np.ndarray, polygon: np.ndarray) -> bool:
    return overlap_depth(polygon, circle_polygon(tuple(point), 1e-4)) > 1e-4  # the tiny circle fits inside


def test_objects_rest_with_their_centre_of_mass_over_their_base(tmp_path):
    rng = np.random.default_rng(5)
    for family in ("compound", "mesh"):
        for k in range(15):
            obj = random_object(rng, f"{family} {k}", mesh_dir=tmp_path, family=family)
            if family == "compound":
                bottom = min(p.pos[2] - p.size[2] / 2 for p in obj.parts)
                base = [p for p in obj.parts if abs(p.pos[2] - p.size[2] / 2 - bottom) < 1e-9]
                support = convex_hull_2d(np.concatenate([p.corners()[:, :2] for p in base]))
                centres = [obj.center_of_mass()[:2]]
            else:
                mesh = trimesh.load(obj.resolved_mesh_path, force="mesh")
                v = mesh.vertices
                support = convex_hull_2d(v[v[:, 2] < v[:, 2].min() + 1e-6][:, :2])
                centres = [obj.center_of_mass()[:2], mesh.center_mass[:2]]
            assert all(_inside(c, support) for c in centres), obj.name


def test_every_family_is_produced_and_sane(tmp_path):
    scene = random_scene(0, 8, mesh_dir=tmp_path)
    assert {o.shape for o in scene.objects} == {"box", "cylinder", "compound", "mesh"}
    cfg = ProceduralConfig()
    for obj in scene.objects:
        assert cfg.mass_range_kg[0] <= obj.mass <= cfg.mass_range_kg[1]
        assert cfg.friction_range[0] <= obj.friction <= cfg.friction_range[1]
        lo, hi = obj.local_bounds()
        assert np.all(np.abs(obj.com_offset[:2]) <= cfg.com_offset_fraction * (hi - lo)[:2] / 2 + 1e-5)
        if obj.shape == "compound":
            assert 2 <= len(obj.parts) <= 4
            np.testing.assert_allclose((lo + hi)[:2] / 2, 0.0, atol=1e-4)  # frame at the bounding-box centre
        if isinstance(obj, MeshObject):
            assert obj.resolved_mesh_path.parent == tmp_path.resolve()
            assert obj.resolved_mesh_path.stat().st_size < 100_000
            assert len(obj.convex_pieces()) == 1


def test_no_meshes_without_a_mesh_dir():
    scene = random_scene(1, 10)
    assert {o.shape for o in scene.objects} == {"box", "cylinder", "compound"}
    with pytest.raises(SceneError, match="needs a mesh_dir"):
        random_object(np.random.default_rng(0), "x", ProceduralConfig(families=("mesh",)))


def test_family_restriction_and_single_object():
    rng = np.random.default_rng(3)
    cfg = ProceduralConfig(families=("cylinder",), cylinder_radius_range_m=(0.03, 0.03))
    obj = random_object(rng, "tin", cfg)
    assert obj.shape == "cylinder" and obj.radius == 0.03 and obj.name == "tin" and obj.pose == (0, 0, 0)


def test_impossible_placement_is_a_clear_error():
    with pytest.raises(SceneError, match="could not place object .* fewer or smaller objects"):
        random_scene(0, 40, table_size=(0.3, 0.3), max_tries=50)


def test_config_validates_ranges():
    with pytest.raises(ValidationError, match="box_side_range_m must satisfy 0 < low <= high"):
        ProceduralConfig(box_side_range_m=(0.2, 0.1))
    with pytest.raises(ValidationError):
        ProceduralConfig(families=("sphere",))

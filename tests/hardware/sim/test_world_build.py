"""The world builder: every shipped scene and random procedural scenes build and rest soundly."""

from pathlib import Path

import numpy as np
import pytest

from dexmove_app.diagnostics import check_world
from hardware.scene import builtin_scenes, combine_friction, load_scene, load_scene_text, random_scene
from hardware.scene.polygon import rectangle
from hardware.sim import SimWorld
from hardware.sim.builder import tile_table
from hardware.sim.config import object_body_name

EXAMPLES = Path(__file__).resolve().parents[3] / "examples" / "scenes"

PATCHED = """
name: patched
table:
  size: [1.0, 0.8]
  friction: 0.5
  friction_combine: geometric
  patches:
    - {name: a, center: [-0.2, 0.0], size: [0.04, 0.8], friction: 0.9}
    - {name: b, center: [0.1, 0.1], size: [0.2, 0.2], friction: 0.2}
objects:
  - {name: box, shape: box, size: [0.1, 0.1, 0.05], mass: 0.4, friction: 0.4, pose: [0.3, -0.2, 0],
     com_offset: [0.02, 0.0, 0.0]}
"""


@pytest.mark.parametrize("name", sorted(builtin_scenes()))
def test_builtin_scenes_are_sound(name):
    report = check_world(load_scene(builtin_scenes()[name]), seconds=0.5)
    assert report.sound, report.problems
    assert report.contacts_at_end >= len(load_scene(builtin_scenes()[name]).objects)


def test_example_scene_with_mesh_and_compound_is_sound():
    report = check_world(load_scene(EXAMPLES / "demo_desk.yaml"), seconds=0.5)
    assert report.sound, report.problems


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_random_procedural_scenes_are_sound(seed, tmp_path):
    # keep the area under the resting hand (home wrist at x = -0.35 m) free
    hand_area = rectangle((-0.35, 0.0), (0.3, 0.3))
    scene = random_scene(seed, n_objects=6, mesh_dir=tmp_path, keep_out=[hand_area])
    report = check_world(scene, seconds=0.5)
    assert report.sound, report.problems


def test_table_tiles_cover_the_table_once_with_patch_friction():
    scene = load_scene_text(PATCHED, source="patched.yaml")
    tiles = tile_table(scene)
    area = sum((t.upper[0] - t.lower[0]) * (t.upper[1] - t.lower[1]) for t in tiles)
    assert area == pytest.approx(1.0 * 0.8)
    rng = np.random.default_rng(0)
    for x, y in rng.uniform([-0.5, -0.4], [0.5, 0.4], (500, 2)):
        owners = [t for t in tiles if t.lower[0] <= x < t.upper[0] and t.lower[1] <= y < t.upper[1]]
        assert len(owners) == 1
        expected = 0.9 if abs(x + 0.2) < 0.02 else 0.2 if (abs(x - 0.1) < 0.1 and abs(y - 0.1) < 0.1) else 0.5
        assert owners[0].friction == expected


def test_object_surface_pairs_mix_friction_and_mass_and_com():
    scene = load_scene_text(PATCHED, source="patched.yaml")
    world = SimWorld(scene)
    m = world.model
    frictions = {m.geom(int(m.pair_geom2[i])).name if m.geom(int(m.pair_geom1[i])).name.startswith("obj_")
                 else m.geom(int(m.pair_geom1[i])).name: float(m.pair_friction[i][0]) for i in range(m.npair)}
    for tile, mu in frictions.items():
        surface = 0.9 if tile.startswith("patch_a") else 0.2 if tile.startswith("patch_b") else 0.5
        assert mu == pytest.approx(combine_friction(0.4, surface, "geometric"))
    b = m.body(object_body_name("box")).id
    assert m.body_mass[b] == pytest.approx(0.4)
    assert np.allclose(m.body_ipos[b], [0.02, 0.0, 0.0])


def test_patches_are_flush_with_the_table_top():
    world = SimWorld(load_scene_text(PATCHED, source="patched.yaml"))
    m, d = world.model, world.data
    for g in world.surface_geom_ids:
        name = m.geom(int(g)).name
        if name == "floor":
            continue
        top = d.geom_xpos[g][2] + m.geom_size[g][2]
        assert abs(top) < 1e-9, name


def test_convex_decomposed_mesh_builds_and_rests(tmp_path):
    text = ((EXAMPLES / "demo_desk.yaml").read_text()
            .replace("mesh: meshes/mug.obj", "mesh: meshes/mug.obj\n    collision: decompose"))
    scene = load_scene_text(text, source="demo_desk_decomposed.yaml", base_dir=EXAMPLES)
    world = SimWorld(scene)
    assert len(world.object_geom_ids("mug")) > 1  # several convex pieces
    report = check_world(scene, seconds=0.5)
    assert report.sound, report.problems

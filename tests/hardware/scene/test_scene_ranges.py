"""Scene numbers have physically sensible ranges, checked at load with file:line (exit 2, never a traceback)."""

from __future__ import annotations

import os

import pytest
from typer.testing import CliRunner

from dexmove_app.cli.main import app
from hardware.errors import SceneError
from hardware.scene import load_scene
from hardware.scene.ranges import MASS_RANGE_KG, OBJECT_SIZE_RANGE_M

from .conftest import BASE_SCENE

runner = CliRunner()
MESH_OBJECT = "  - name: mug\n    shape: mesh\n    mesh: meshes/{mesh}\n    mass: 0.3\n    pose: [-0.3, 0.0, 0]\n"

# (old, new, line, field, fragment): each was a traceback (exit 1) or silently accepted before
CASES = {
    "mass 1e-300": ("mass: 0.5", "mass: 1.0e-300", 8, "objects[0] (book).mass", "must be in 0.001 .. 100 kg"),
    "mass 1e308": ("mass: 0.5", "mass: 1.0e308", 8, "objects[0] (book).mass", "got 1e+308"),
    "mass .inf": ("mass: 0.5", "mass: .inf", 8, "objects[0] (book).mass", "must be a finite number"),
    "height 1e308": ("[0.2, 0.1, 0.03]", "[0.2, 0.1, 1e308]", 7, "objects[0] (book).size[2]", "0.002 .. 2 m"),
    "size 1 um": ("[0.2, 0.1, 0.03]", "[0.2, 0.1, 1e-6]", 7, "objects[0] (book).size[2]", "0.002 .. 2 m"),
    "table 1e308": ("size: [1.0, 0.8]", "size: [1e308, 0.8]", 3, "table.size[0]", "0.1 .. 5 m"),
    "friction 1e308": ("mass: 0.5", "mass: 0.5\n    friction: 1e308", 9, "objects[0] (book).friction", "0.01 .. 3"),
    "table friction 0": ("size: [1.0, 0.8]", "size: [1.0, 0.8]\n  friction: 0.001", 4, "table.friction",
                         "0.01 .. 3"),
    "yaw 1e20": ("[0.3, 0.2, 0]", "[0.3, 0.2, 1e20]", 14, "objects[1] (can).pose[2]", "-3600 .. 3600 deg"),
    "5000 digits": ("mass: 0.5", "mass: " + "9" * 5000, 8, "", "an integer with 5000 digits"),
    "region 1e308": ("name: test_desk", "name: test_desk\nregions:\n  - {name: r, center: [0, 0], size: [1e308, 0.1]}",
                     3, "regions[0] (r).size[0]", "0.002 .. 5 m"),
    "region yaw": ("name: test_desk", "name: test_desk\nregions:\n  - {name: r, center: [0, 0], size: [0.1, 0.1], "
                   "yaw: 1e300}", 3, "regions[0] (r).yaw", "-3600 .. 3600"),
    "person far": ("name: test_desk", "name: test_desk\npeople:\n  - {name: p, position: [1e9, 0]}", 3,
                   "people[0] (p).position[0]", "-10 .. 10 m"),
    "compound too big": ("shape: box\n    size: [0.2, 0.1, 0.03]", "shape: compound\n    parts:\n"
                         "      - {size: [0.1, 0.1, 0.03], pos: [0, 0, 0]}\n      - {size: [0.1, 0.1, 0.03], "
                         "pos: [9, 0, 0]}", 8, "objects[0] (book).parts", "each extent must be in 0.002 .. 2 m"),
}


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_out_of_range_numbers_name_file_line_and_field(case, write_scene):
    old, new, line, field, fragment = CASES[case]
    assert old in BASE_SCENE
    path = write_scene(BASE_SCENE.replace(old, new, 1))
    with pytest.raises(SceneError) as info:
        load_scene(path)
    (problem,) = info.value.problems
    assert problem.startswith(f"{path}:{line}: {field}" if field else f"{path}:{line}: "), problem
    assert fragment in problem


def test_the_documented_ranges_hold_the_shipped_scenes():
    from hardware.scene import builtin_scenes

    for path in builtin_scenes().values():
        scene = load_scene(path)
        for obj in scene.objects:
            assert MASS_RANGE_KG[0] <= obj.mass <= MASS_RANGE_KG[1]
            lo, hi = obj.local_bounds()
            assert OBJECT_SIZE_RANGE_M[0] <= min(hi - lo) and max(hi - lo) <= OBJECT_SIZE_RANGE_M[1]


def test_mesh_path_problems_say_what_the_path_is(write_scene, tmp_path):
    (tmp_path / "meshes").mkdir(exist_ok=True)
    (tmp_path / "meshes" / "folder.obj").mkdir()
    os.symlink(tmp_path / "meshes" / "b.obj", tmp_path / "meshes" / "a.obj")
    os.symlink(tmp_path / "meshes" / "a.obj", tmp_path / "meshes" / "b.obj")
    (tmp_path / "meshes" / "nan.obj").write_text("v 0 0 0\nv 0.1 0 0\nv nan 0.1 0\nv 0 0 0.1\n"
                                                 "f 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n")
    expected = {"folder.obj": "is a directory, not a mesh file", "a.obj": "symbolic link loop",
                "nan.obj": "1 of its vertices are not finite numbers (the first: vertex 3: [nan, 0.1, 0.0])"}
    for mesh, fragment in expected.items():
        path = write_scene(BASE_SCENE + MESH_OBJECT.format(mesh=mesh))
        with pytest.raises(SceneError) as info:
            load_scene(path)
        (problem,) = info.value.problems
        assert problem.startswith(f"{path}:17: objects[2] (mug).mesh: "), problem
        assert fragment in problem and "not found" not in problem


def test_scene_file_symlink_loop_and_directory(tmp_path):
    os.symlink(tmp_path / "b.yaml", tmp_path / "a.yaml")
    os.symlink(tmp_path / "a.yaml", tmp_path / "b.yaml")
    with pytest.raises(SceneError, match="symbolic link loop"):
        load_scene(tmp_path / "a.yaml")
    with pytest.raises(SceneError, match="is a directory, not a scene file"):
        load_scene(tmp_path)


@pytest.mark.parametrize("old, new", [("mass: 0.5", "mass: 1.0e-300"), ("size: [1.0, 0.8]", "size: [1.0e308, 0.8]"),
                                      ("mass: 0.5", "mass: " + "9" * 5000), ("[0.3, 0.2, 0]", "[0.3, 0.2, 1.0e20]")])
def test_sim_check_exits_2_without_a_traceback(write_scene, old, new):
    path = write_scene(BASE_SCENE.replace(old, new, 1))
    res = runner.invoke(app, ["sim", "check", str(path)])
    assert res.exit_code == 2, res.output
    assert res.exception is None or isinstance(res.exception, SystemExit)
    assert f"{path}:" in " ".join(res.output.split())


def test_sim_check_on_a_scene_symlink_loop_exits_2(tmp_path):
    os.symlink(tmp_path / "b.yaml", tmp_path / "a.yaml")
    os.symlink(tmp_path / "a.yaml", tmp_path / "b.yaml")
    res = runner.invoke(app, ["sim", "check", str(tmp_path / "a.yaml")])
    assert res.exit_code == 2 and "symbolic link loop" in res.output
    assert res.exception is None or isinstance(res.exception, SystemExit)

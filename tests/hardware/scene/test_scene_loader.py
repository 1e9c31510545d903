"""Scene loader: every failure is a SceneError naming the file, the line, the field and the fix."""

from __future__ import annotations

from pathlib import Path

import pytest

from hardware.errors import SceneError
from hardware.scene import (
    builtin_scenes,
    default_scene_path,
    load_default_scene,
    load_scene,
    load_scene_text,
    resolve_scene,
)

from .conftest import BASE_SCENE

MUG_OBJECT = "  - name: mug\n    shape: mesh\n    mesh: meshes/{mesh}\n    mass: 0.3\n    pose: [-0.3, 0.0, 0]\n"

# (old text, new text, YAML line, field path, other fragments the message must contain)
CASES = {
    "unknown shape": ("shape: cylinder", "shape: sphere", 11, "objects[1] (can).shape",
                      ["unknown shape 'sphere'", "box, cylinder, compound, mesh"]),
    "missing shape": ("    shape: cylinder\n", "", 10, "objects[1] (can).shape", ["missing key 'shape'"]),
    "negative mass": ("mass: 0.5", "mass: -1", 8, "objects[0] (book).mass", ["must be > 0", "got -1"]),
    "zero mass": ("mass: 0.5", "mass: 0", 8, "objects[0] (book).mass", ["must be > 0"]),
    "mass: heavy": ("mass: 0.5", "mass: heavy", 8, "objects[0] (book).mass", ["expected a number", "'heavy'"]),
    "mass: yes": ("mass: 0.5", "mass: yes", 8, "objects[0] (book).mass", ["expected a number", "True"]),
    "missing mass": ("    mass: 0.5\n", "", 5, "objects[0] (book).mass", ["missing required key 'mass'"]),
    "missing size": ("    size: [0.2, 0.1, 0.03]\n", "", 5, "objects[0] (book).size",
                     ["missing required key 'size'", "full extents"]),
    "negative size": ("[0.2, 0.1, 0.03]", "[0.2, -0.1, 0.03]", 7, "objects[0] (book).size[1]",
                      ["must be > 0", "got -0.1"]),
    "box size too short": ("[0.2, 0.1, 0.03]", "[1, 2]", 7, "objects[0] (book).size",
                           ["expected 3 values, got 2", "[1, 2]", "full extents (x, y, z)"]),
    "box size too long": ("[0.2, 0.1, 0.03]", "[1, 2, 3, 4]", 7, "objects[0] (book).size",
                          ["expected 3 values, got 4"]),
    "size not a list": ("[0.2, 0.1, 0.03]", "big", 7, "objects[0] (book).size", ["expected a list", "'big'"]),
    "duplicate name": ("name: can", "name: Book", 10, "objects[1] (Book).name",
                       ["'Book' is already used by objects[0] (book)"]),
    "duplicate alias": ("    mass: 0.2\n", "    mass: 0.2\n    aliases: [BOOK]\n", 14,
                        "objects[1] (can).aliases[0]", ["'BOOK' is already used by objects[0] (book)"]),
    "overlap": ("[0.3, 0.2, 0]", "[0.1, 0.0, 0]", 14, "objects[1] (can).pose",
                ["'can' overlaps objects[0] (book) by 0.030 m"]),
    "off table": ("[0.3, 0.2, 0]", "[0.49, 0.2, 0]", 14, "objects[1] (can).pose",
                  ["sticks out of the table by 0.020 m past the +x (far) edge"]),
    "unknown key": ("mass: 0.5", "mass: 0.5\n    frction: 0.3", 9, "objects[0] (book).frction",
                    ["unknown key 'frction'", "did you mean 'friction'?"]),
    "unknown top-level key": ("name: test_desk", "name: test_desk\nobjets: []", 2, "objets",
                              ["did you mean 'objects'?"]),
    "unknown colour": ("mass: 0.5", "mass: 0.5\n    color: blu", 9, "objects[0] (book).color",
                       ["unknown colour 'blu'", "did you mean 'blue'?", "navy"]),
    "bad friction_combine": ("size: [1.0, 0.8]", "size: [1.0, 0.8]\n  friction_combine: product", 4,
                             "table.friction_combine", ["'geometric'", "product"]),
    "patch off the table": ("size: [1.0, 0.8]\n", "size: [1.0, 0.8]\n  patches:\n"
                            "    - {name: tape, center: [0.49, 0.0], size: [0.04, 0.8], friction: 0.9}\n", 5,
                            "table.patches[0] (tape)", ["sticks out of the table by 0.010 m"]),
    "centre of mass outside": ("mass: 0.5", "mass: 0.5\n    com_offset: [0.2, 0, 0]", 9,
                               "objects[0] (book).com_offset", ["outside the object's bounding box"]),
    "duplicate key": ("mass: 0.5", "mass: 0.5\n    mass: 0.6", 9, "objects[0] (book).mass",
                      ["duplicate key 'mass'", "line 8"]),
    "compound part": ("shape: box\n    size: [0.2, 0.1, 0.03]", "shape: compound\n    parts:\n"
                      "      - {size: [0.1, 0.1], pos: [0, 0, 0]}", 8, "objects[0] (book).parts[0].size",
                      ["expected 3 values, got 2"]),
    "region off the table": ("name: test_desk", "name: test_desk\nregions:\n  - {name: r, center: [2, 0], "
                             "size: [0.1, 0.1]}", 3, "regions[0] (r).center", ["off the table"]),
}


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_error_names_file_line_field_and_value(case, write_scene):
    old, new, line, field, fragments = CASES[case]
    assert old in BASE_SCENE
    path = write_scene(BASE_SCENE.replace(old, new, 1))
    with pytest.raises(SceneError) as info:
        load_scene(path)
    err = info.value
    assert err.path == str(path)
    assert len(err.problems) == 1, err.problems
    problem = err.problems[0]
    assert problem.startswith(f"{path}:{line}: {field}: "), problem
    for fragment in fragments:
        assert fragment in problem
    assert problem in str(err)


def test_base_scene_is_valid(write_scene):
    scene = load_scene(write_scene(BASE_SCENE))
    assert scene.object_names == ["book", "can"]


def test_several_problems_are_reported_at_once(write_scene):
    text = BASE_SCENE.replace("mass: 0.5", "mass: -1").replace("shape: cylinder", "shape: cone")
    with pytest.raises(SceneError) as info:
        load_scene(write_scene(text))
    problems = info.value.problems
    assert len(problems) == 2
    assert ":8: objects[0] (book).mass" in problems[0] and ":11: objects[1] (can).shape" in problems[1]


def test_missing_mesh_names_the_resolved_path(write_scene, tmp_path):
    path = write_scene(BASE_SCENE + MUG_OBJECT.format(mesh="nope.obj"))
    with pytest.raises(SceneError) as info:
        load_scene(path)
    (problem,) = info.value.problems
    assert problem.startswith(f"{path}:17: objects[2] (mug).mesh: mesh file not found: ")
    assert str(tmp_path.resolve() / "meshes" / "nope.obj") in problem


def test_mesh_paths_are_relative_to_the_scene_file(write_scene, tmp_path, monkeypatch):
    path = write_scene(BASE_SCENE + MUG_OBJECT.format(mesh="mug.obj"))
    monkeypatch.chdir(Path("/"))
    mug = load_scene(path).object("mug")
    assert mug.resolved_mesh_path == tmp_path.resolve() / "meshes" / "mug.obj"


def test_bad_mesh_file_is_a_scene_error(write_scene, tmp_path):
    path = write_scene(BASE_SCENE + MUG_OBJECT.format(mesh="broken.obj"))
    (tmp_path / "meshes" / "broken.obj").write_text("this is not a mesh\n")
    with pytest.raises(SceneError) as info:
        load_scene(path)
    (problem,) = info.value.problems
    assert f"{path}:17: objects[2] (mug).mesh:" in problem and "broken.obj" in problem


def test_file_not_found(tmp_path):
    missing = tmp_path / "nope.yaml"
    with pytest.raises(SceneError) as info:
        load_scene(missing)
    assert info.value.path == str(missing)
    assert "file not found" in info.value.problems[0] and str(missing) in info.value.problems[0]


def test_yaml_syntax_error_gives_the_line(write_scene):
    path = write_scene(BASE_SCENE.replace("mass: 0.2", "mass: [0.2"))
    with pytest.raises(SceneError) as info:
        load_scene(path)
    (problem,) = info.value.problems
    assert problem.startswith(f"{path}:14: YAML syntax error")
    assert "line 13" in problem  # where the unclosed list started


def test_top_level_must_be_a_mapping(write_scene):
    path = write_scene("- name: book\n- name: can\n")
    with pytest.raises(SceneError, match="expected a mapping with keys name, description, table, objects"):
        load_scene(path)
    with pytest.raises(SceneError, match="the file is empty"):
        load_scene(write_scene(""))


def test_objects_must_not_be_empty():
    with pytest.raises(SceneError) as info:
        load_scene_text("name: x\ntable: {size: [1, 1]}\nobjects: []\n")
    assert info.value.problems == ["<string>:3: objects: needs at least 1 entry, got none"]


def test_load_scene_text_uses_base_dir_for_meshes(tmp_path):
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "mug.obj").write_text(Path(resolve_scene("default")).parent.joinpath(
        "meshes", "mouse.obj").read_text())
    scene = load_scene_text(BASE_SCENE + MUG_OBJECT.format(mesh="mug.obj"), source="inline", base_dir=tmp_path)
    assert scene.source_path is None
    assert scene.object("mug").resolved_mesh_path == (tmp_path / "meshes" / "mug.obj").resolve()


def test_builtin_scenes_and_resolution(tmp_path):
    builtins = builtin_scenes()
    assert builtins["default"] == default_scene_path()
    assert resolve_scene(None) == default_scene_path()
    assert resolve_scene("fric_b") == builtins["fric_b"]
    own = tmp_path / "mine.yaml"
    own.write_text(BASE_SCENE)
    assert resolve_scene(str(own)) == own
    with pytest.raises(SceneError, match="no such scene.*default, fric_b"):
        resolve_scene("kitchen")
    assert load_default_scene().source_path == default_scene_path().resolve()


def test_the_unseen_scene_holds_shapes_synthesis_never_draws():
    scene = load_scene(resolve_scene("unseen"))
    default_names = {o.name for o in load_default_scene().objects}
    assert [o.name for o in scene.objects] == ["triangle", "pentagon", "hexagon", "t block"]
    for obj in scene.objects:
        assert obj.name not in default_names
        if obj.shape == "mesh":  # procedural synthesis never draws meshes; these are prisms, not the mouse
            assert "prism" in str(obj.mesh)
        else:  # the one compound is flat (one layer), unlike the stepped brick stacks synthesis draws
            assert obj.shape == "compound"
            assert len({p.pos[2] for p in obj.parts}) == 1

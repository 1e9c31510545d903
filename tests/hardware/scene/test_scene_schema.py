"""Scene schema: the shipped scenes load; units, footprints, bounds, colours and lookups."""

from __future__ import annotations

import doctest
import math

import numpy as np
import pytest
from pydantic import ValidationError

import hardware.scene
from hardware.errors import RegistryError
from hardware.geometry import Pose2D
from hardware.scene import (
    BoxObject,
    BoxPart,
    CompoundObject,
    CylinderObject,
    MeshObject,
    Person,
    Region,
    Scene,
    Table,
    builtin_scenes,
    combine_friction,
    load_default_scene,
    load_scene,
)
from hardware.scene.polygon import overlap_depth, polygon_area, polygon_distance

from .conftest import DEMO_DESK, MUG


def box(**kw) -> BoxObject:
    return BoxObject(**{"name": "b", "mass": 0.5, "size": (0.2, 0.1, 0.04), "pose": (0.0, 0.0, 0.0), **kw})


def test_demo_desk_from_the_issue_loads():
    scene = load_scene(DEMO_DESK)
    assert scene.name == "demo_desk"
    assert scene.source_path == DEMO_DESK.resolve()
    assert scene.object_names == ["book", "lego", "mug"]
    assert scene.object("novel") is scene.object("book")
    assert scene.table.patches[0].friction == 0.9
    mug = scene.object("mug")
    assert isinstance(mug, MeshObject)
    assert mug.resolved_mesh_path == MUG.resolve() and mug.resolved_mesh_path.is_absolute()
    assert scene.region("region 1").contains((0.25, 0.25))
    assert scene.person("person").position == (0.45, 0.45)


def test_default_scene_has_the_six_benchmark_objects():
    scene = load_default_scene()
    assert scene.name == "dexmove_desk"
    assert scene.table.size == (1.0, 0.8) and scene.table.friction == 0.5
    shapes = {o.name: o.shape for o in scene.objects}
    assert shapes == {"lego": "compound", "keyboard": "box", "mouse": "mesh", "book": "box",
                      "large can": "cylinder", "small can": "cylinder"}
    assert all(o.category for o in scene.objects)
    assert scene.object("big can").size == (0.05, 0.12)
    assert scene.object("little can").size == (0.033, 0.09)
    assert scene.object("novel").size == (0.21, 0.15, 0.03)
    assert len(scene.object("lego").parts) == 4
    lo, hi = scene.object("mouse").local_bounds()
    np.testing.assert_allclose(hi - lo, [0.115, 0.062, 0.038], atol=1e-6)
    assert 0.08 <= scene.object("mouse").mass <= 0.12
    assert {"region 1", "region 2"} <= {r.name for r in scene.regions}
    assert not scene.table.contains(scene.person("person").position)


def test_default_scene_layout_is_reachable_and_spaced():
    scene = load_default_scene()
    prints = [o.footprint() for o in scene.objects]
    for fp in prints:
        assert fp[:, 0].min() >= -0.3 and fp[:, 0].max() <= 0.3  # within reach from the robot side
    for i in range(len(prints)):
        for j in range(i + 1, len(prints)):
            assert polygon_distance(prints[i], prints[j]) >= 0.05, (scene.objects[i].name, scene.objects[j].name)
        for region in scene.regions:
            assert overlap_depth(prints[i], region.rectangle()) < 0.0


def test_fric_b_has_four_tape_strips_and_the_default_objects():
    scenes = builtin_scenes()
    assert {"default", "fric_b"} <= set(scenes)
    fric_b, default = load_scene(scenes["fric_b"]), load_default_scene()
    patches = fric_b.table.patches
    assert len(patches) == 4 and len({p.friction for p in patches}) == 4
    assert all(p.size == (0.04, fric_b.table.size[1]) for p in patches)  # 4 cm wide, across the table along y
    assert fric_b.objects == default.objects
    assert fric_b.table.friction_at(patches[3].center) == patches[3].friction
    assert fric_b.table.friction_at((-0.4, 0.0)) == fric_b.table.friction


def test_pose_degrees_become_radians():
    obj = box(pose=(0.1, -0.2, 45.0))
    assert obj.pose == (0.1, -0.2, 45.0)  # the file's units are kept
    assert obj.pose2d == Pose2D(0.1, -0.2, math.pi / 4)
    assert Region(name="r", center=(0, 0), size=(0.1, 0.1), yaw=90).yaw_rad == pytest.approx(math.pi / 2)
    assert Person(name="p", position=(0, 0), yaw=-90).yaw_rad == pytest.approx(-math.pi / 2)
    facing = Person(name="p", position=(0.7, 0.0)).yaw_rad  # not given: faces the table centre (-x)
    assert (math.cos(facing), math.sin(facing)) == pytest.approx((-1.0, 0.0))


def test_box_bounds_footprint_and_rest_height():
    obj = box(pose=(0.1, 0.2, 90.0))
    lo, hi = obj.local_bounds()
    np.testing.assert_allclose(lo, [-0.1, -0.05, -0.02])
    np.testing.assert_allclose(hi, [0.1, 0.05, 0.02])
    assert obj.rest_height() == pytest.approx(0.02)
    fp = obj.footprint()
    assert fp.shape == (4, 2)
    np.testing.assert_allclose(fp.min(0), [0.05, 0.1], atol=1e-12)  # turned by 90 deg: 0.1 x 0.2 on the table
    np.testing.assert_allclose(fp.max(0), [0.15, 0.3], atol=1e-12)
    assert polygon_area(fp) == pytest.approx(0.02)  # positive: counter-clockwise


def test_cylinder_bounds_and_footprint():
    can = CylinderObject(name="c", mass=0.2, size=(0.05, 0.12), pose=(0.2, -0.1, 30.0))
    lo, hi = can.local_bounds()
    np.testing.assert_allclose(lo, [-0.05, -0.05, -0.06])
    np.testing.assert_allclose(hi, [0.05, 0.05, 0.06])
    assert can.rest_height() == pytest.approx(0.06)
    fp = can.footprint()
    np.testing.assert_allclose(np.linalg.norm(fp - [0.2, -0.1], axis=1), 0.05)
    assert polygon_area(fp) == pytest.approx(math.pi * 0.05**2, rel=0.01)


def test_compound_bounds_footprint_and_rest_height():
    lego = CompoundObject(
        name="l", mass=0.1, pose=(0.0, 0.0, 0.0),
        parts=[BoxPart(size=(0.06, 0.03, 0.02)), BoxPart(size=(0.03, 0.03, 0.02), pos=(0.015, 0.0, 0.02))],
    )
    lo, hi = lego.local_bounds()
    np.testing.assert_allclose(lo, [-0.03, -0.015, -0.01])
    np.testing.assert_allclose(hi, [0.03, 0.015, 0.03])
    assert lego.rest_height() == pytest.approx(0.01)
    np.testing.assert_allclose(lego.geometric_center(), [0.0, 0.0, 0.01])
    turned = CompoundObject(name="t", mass=0.1, pose=(0, 0, 0), parts=[BoxPart(size=(0.06, 0.02, 0.01), yaw=90)])
    np.testing.assert_allclose(turned.local_bounds()[1], [0.01, 0.03, 0.005], atol=1e-12)
    np.testing.assert_allclose(np.ptp(lego.with_pose(0.1, 0.0, 90.0).footprint(), axis=0), [0.03, 0.06])


def test_mesh_bounds_scale_and_footprint():
    mug = MeshObject(name="m", mass=0.3, mesh=str(MUG), pose=(0.0, 0.0, 0.0))
    lo, hi = mug.local_bounds()
    np.testing.assert_allclose(hi - lo, [0.1087, 0.08, 0.1], atol=1e-3)  # body 0.08 m wide, handle on +x
    assert mug.rest_height() == pytest.approx(0.05)  # origin at mid-height on the body axis
    big = MeshObject(name="m", mass=0.3, mesh=str(MUG), pose=(0.0, 0.0, 0.0), scale=2.0)
    np.testing.assert_allclose(big.local_bounds()[1], 2 * hi)
    squashed = MeshObject(name="m", mass=0.3, mesh=str(MUG), pose=(0.0, 0.0, 0.0), scale=(1.0, 1.0, 0.5))
    assert squashed.rest_height() == pytest.approx(0.025)
    fp = mug.with_pose(0.1, 0.0, 180.0).footprint()
    assert fp[:, 0].min() == pytest.approx(0.1 - hi[0], abs=1e-9)  # the handle now points to -x
    assert polygon_area(fp) > 0


def test_rgba_from_names_hex_and_defaults():
    assert box(color="red").rgba() == (1.0, 0.0, 0.0, 1.0)
    assert box(color="Light Blue").rgba() == pytest.approx((173 / 255, 216 / 255, 230 / 255, 1.0))
    assert box(color="#336699").rgba() == pytest.approx((0.2, 0.4, 0.6, 1.0))
    assert box(color="grey").rgba() == box(color="gray").rgba()
    for name in ["green", "blue", "yellow", "orange", "purple", "pink", "brown", "black", "white", "cyan",
                 "magenta", "beige", "silver", "navy"]:
        assert all(0.0 <= c <= 1.0 for c in box(color=name).rgba())
    can = CylinderObject(name="c", mass=0.2, size=(0.05, 0.1), pose=(0, 0, 0))
    assert box().rgba() == BoxObject.DEFAULT_RGBA != can.rgba() == CylinderObject.DEFAULT_RGBA
    with pytest.raises(ValidationError, match="unknown colour 'blu'.*did you mean 'blue'"):
        box(color="blu")


def test_names_and_lookup():
    obj = box(name="  large   can ", aliases=["big can"])
    assert obj.name == "large can"
    assert obj.all_names() == ["large can", "big can"]
    scene = Scene(name="s", table=Table(size=(1.0, 0.8)), objects=[obj],
                  regions=[Region(name="region 1", center=(0.3, 0.3), size=(0.1, 0.1))])
    assert scene.object("BIG CAN") is obj
    with pytest.raises(RegistryError, match="no object named 'mug'.*'large can', 'big can'"):
        scene.object("mug")
    with pytest.raises(RegistryError, match="did you mean 'region 1'"):
        scene.region("region 11")
    with pytest.raises(RegistryError, match="known: none"):
        scene.person("person")
    assert scene.source_path is None


def test_scene_rejects_overlaps_but_allows_touching():
    table = Table(size=(1.0, 0.8))
    a = box(name="a", size=(0.1, 0.1, 0.1))
    Scene(name="s", table=table, objects=[a, box(name="b", size=(0.1, 0.1, 0.1), pose=(0.1, 0.0, 0.0))])
    Scene(name="s", table=table, objects=[a, box(name="b", size=(0.1, 0.1, 0.1), pose=(0.0995, 0.0, 0.0))])
    with pytest.raises(ValidationError, match="'b' overlaps objects\\[0\\] \\(a\\) by 0.005 m"):
        Scene(name="s", table=table, objects=[a, box(name="b", size=(0.1, 0.1, 0.1), pose=(0.095, 0.0, 0.0))])


def test_region_contains_respects_yaw():
    region = Region(name="r", center=(0.2, 0.0), size=(0.2, 0.05), yaw=90)
    assert region.contains((0.2, 0.09))
    assert not region.contains((0.29, 0.0))


def test_friction_combination_rules():
    assert combine_friction(0.4, 0.9) == pytest.approx(0.6)
    assert combine_friction(0.4, 0.9, "min") == 0.4
    assert combine_friction(0.4, 0.9, "max") == 0.9
    assert combine_friction(0.4, 0.9, "mean") == pytest.approx(0.65)
    assert Table(size=(1, 1)).friction_combine == "geometric"
    with pytest.raises(ValidationError):
        Table(size=(1, 1), friction_combine="product")


def test_center_of_mass_adds_the_offset_to_the_geometric_centre():
    obj = box(com_offset=(0.01, -0.02, 0.0))
    np.testing.assert_allclose(obj.center_of_mass(), [0.01, -0.02, 0.0])


def test_models_are_frozen_and_compare_by_value():
    obj = box()
    with pytest.raises(ValidationError):
        obj.mass = 2.0  # type: ignore[misc]
    obj.footprint()
    assert obj == box()
    assert load_default_scene() == load_default_scene()


def test_package_exports_and_docstring_example():
    assert all(hasattr(hardware.scene, name) for name in hardware.scene.__all__)
    assert {"load_scene", "Scene", "SceneObject", "random_scene"} <= set(hardware.scene.__all__)
    result = doctest.testmod(hardware.scene)
    assert result.attempted > 0 and result.failed == 0

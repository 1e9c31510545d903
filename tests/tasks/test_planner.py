"""The tidy planner: occupied targets freed first, a parking spot on a cycle, detours, and honest failure."""

from __future__ import annotations

import pytest

from hardware.geometry import Pose2D
from hardware.scene import load_scene_text
from hardware.scene.polygon import overlap_depth
from tasks import PlanningError, plan_all
from tasks.planner import PlannerConfig, corridor, next_move

SCENE = """\
name: plan
table: {size: [1.0, 0.8]}
objects:
  - {name: a, shape: cylinder, size: [0.04, 0.1], mass: 0.2, pose: [-0.2, 0.0, 0]}
  - {name: b, shape: cylinder, size: [0.04, 0.1], mass: 0.2, pose: [0.0, 0.0, 0]}
  - {name: c, shape: box, size: [0.06, 0.3, 0.05], mass: 0.3, pose: [0.2, 0.0, 0]}
"""


@pytest.fixture(scope="module")
def scene():
    return load_scene_text(SCENE)


def _poses(scene):
    return {o.name: o.pose2d for o in scene.objects}


def _check_collision_free(scene, poses, moves, clearance):
    """Replay the plan: no move's corridor may touch another object where it is at that time."""
    current = dict(poses)
    for m in moves:
        path = corridor(scene, m.object, current[m.object], m.target)
        for other, p in current.items():
            if other != m.object:
                assert overlap_depth(path, scene.object(other).footprint(p)) <= 0, (m, other)
        current[m.object] = m.target
    return current


def test_occupied_target_is_freed_first(scene):
    targets = {"a": Pose2D(0.0, 0.0, 0.0), "b": Pose2D(0.0, 0.3, 0.0)}  # a goes where b is
    moves = plan_all(scene, _poses(scene), targets)
    assert [(m.object, m.kind) for m in moves] == [("b", "place"), ("a", "place")]
    _check_collision_free(scene, _poses(scene), moves, 0.01)


def test_swap_is_broken_with_a_parking_spot(scene):
    targets = {"a": Pose2D(0.0, 0.0, 0.0), "b": Pose2D(-0.2, 0.0, 0.0)}
    moves = plan_all(scene, _poses(scene), targets)
    assert [m.kind for m in moves].count("park") == 1 and len(moves) == 3
    final = _check_collision_free(scene, _poses(scene), moves, 0.01)
    assert final["a"] == targets["a"] and final["b"] == targets["b"]


def test_detour_around_a_fixed_obstacle(scene):
    targets = {"b": Pose2D(0.35, 0.0, 0.0)}  # straight through c, which stays
    moves = plan_all(scene, _poses(scene), targets)
    assert {m.object for m in moves} == {"b"}  # around c: nothing else is moved
    assert [m.kind for m in moves[:-1]] == ["via"] * (len(moves) - 1) and moves[-1].kind == "place"
    assert len(moves) >= 2
    final = _check_collision_free(scene, _poses(scene), moves, 0.01)
    assert final["b"] == targets["b"] and final["c"] == _poses(scene)["c"]


def test_without_detours_the_blocker_is_parked_and_put_back(scene):
    targets = {"b": Pose2D(0.35, 0.0, 0.0)}
    moves = plan_all(scene, _poses(scene), targets, PlannerConfig(detours=False))
    assert [(m.object, m.kind) for m in moves] == [("c", "park"), ("b", "place"), ("c", "place")]
    assert moves[0].home == _poses(scene)["c"]
    final = _check_collision_free(scene, _poses(scene), moves, 0.01)
    assert final["b"] == targets["b"] and final["c"] == _poses(scene)["c"]


def test_done_objects_need_no_move_and_impossible_plans_fail(scene):
    assert next_move(scene, _poses(scene), {"a": Pose2D(-0.2, 0.005, 0.0)}) is None  # within 1 cm
    walled = load_scene_text(SCENE.replace("size: [0.06, 0.3, 0.05]", "size: [0.06, 0.79, 0.05]"))
    with pytest.raises(PlanningError, match=r"no collision-free order of moves found .*: b blocked by c"):
        plan_all(walled, _poses(walled), {"b": Pose2D(0.35, 0.0, 0.0)}, PlannerConfig(park_max_radius_m=0.2))


BYSTANDER = """\
name: gap
table: {size: [1.0, 0.8]}
objects:
  - {name: a, shape: cylinder, size: [0.04, 0.1], mass: 0.2, pose: [-0.3, 0.0, 0]}
  - {name: b, shape: cylinder, size: [0.045, 0.1], mass: 0.2, pose: [0.0, 0.0, 0]}
  - {name: top, shape: box, size: [0.06, 0.3, 0.05], mass: 1.0, pose: [0.0, 0.25, 0]}
  - {name: bottom, shape: box, size: [0.06, 0.3, 0.05], mass: 1.0, pose: [0.0, -0.25, 0]}
"""


def test_a_bystander_in_a_gap_is_parked_and_put_back():
    scene = load_scene_text(BYSTANDER)
    poses = _poses(scene)
    moves = plan_all(scene, poses, {"a": Pose2D(0.3, 0.0, 0.0)})
    assert [(m.object, m.kind) for m in moves] == [("b", "park"), ("a", "place"), ("b", "place")]
    assert moves[0].home == poses["b"] and moves[2].target == poses["b"]
    _check_collision_free(scene, poses, moves, 0.01)
    with pytest.raises(PlanningError):
        plan_all(scene, poses, {"a": Pose2D(0.3, 0.0, 0.0)}, PlannerConfig(move_bystanders=False))
    with pytest.raises(PlanningError):  # a toppled or given-up object is an obstacle, never parked
        plan_all(scene, poses, {"a": Pose2D(0.3, 0.0, 0.0)}, fixed={"b"})


TWO_BYSTANDERS = """\
name: two
table: {size: [1.0, 0.8]}
objects:
  - {name: a, shape: cylinder, size: [0.04, 0.1], mass: 0.2, pose: [-0.35, 0.0, 0]}
  - {name: b, shape: cylinder, size: [0.04, 0.1], mass: 0.2, pose: [-0.1, 0.0, 0]}
  - {name: c, shape: cylinder, size: [0.04, 0.1], mass: 0.2, pose: [0.1, 0.0, 0]}
"""


def test_two_bystanders_in_the_way_are_both_parked_before_either_goes_back():
    """Parking b leaves c in the way: b's way home is clear, but going back first would only block again
    (before: the search put b straight back and refused)."""
    scene = load_scene_text(TWO_BYSTANDERS)
    poses = _poses(scene)
    moves = plan_all(scene, poses, {"a": Pose2D(0.35, 0.0, 0.0)}, PlannerConfig(detours=False))
    kinds = [(m.object, m.kind) for m in moves]
    assert kinds.index(("a", "place")) == 2 and sorted(kinds[:2]) == [("b", "park"), ("c", "park")]
    assert sorted(kinds[3:]) == [("b", "place"), ("c", "place")]
    final = _check_collision_free(scene, poses, moves, 0.01)
    assert final["b"] == poses["b"] and final["c"] == poses["c"]


def test_an_object_left_close_to_another_may_move_away_but_not_into_it(scene):
    from tasks.placement import path_blockers

    poses = {**_poses(scene), "a": Pose2D(-0.0855, 0.0, 0.0)}  # 5 mm from b, inside the 1 cm clearance
    away = {"a": Pose2D(-0.3, 0.0, 0.0)}
    no_hand = PlannerConfig(hand=False)  # the object alone: its own outline may leave a too-close neighbour
    assert [(m.object, m.kind) for m in plan_all(scene, poses, away, no_hand)] == [("a", "place")]
    along = {"a": Pose2D(-0.0855, 0.25, 0.0)}  # sideways: the gap never shrinks
    assert [(m.object, m.kind) for m in plan_all(scene, poses, along, no_hand)] == [("a", "place")]
    others = {"b": scene.object("b").footprint(poses["b"])}
    start = scene.object("a").footprint(poses["a"])
    towards = corridor(scene, "a", poses["a"], Pose2D(-0.083, 0.0, 0.0), hand=False)  # 2.5 mm closer
    assert path_blockers(towards, start, others, 0.01) == ["b"]
    assert path_blockers(corridor(scene, "a", poses["a"], away["a"], hand=False), start, others, 0.01) == []
    # with the hand: pushing a away from b needs the fingers between them, where there is no room
    with_hand = corridor(scene, "a", poses["a"], away["a"], hand=True)
    assert path_blockers(with_hand, start, others, 0.01) == ["b"]


def test_a_neighbour_a_skill_had_no_room_beside_is_kept_apart_from_the_objects_moves(scene):
    """``apart``: b's way along y passes c by 12 cm - clear for the corridor, but a skill reported no room for
    its hand beside c: with ``apart_m`` 15 cm c blocks b's move, so c is parked first or b goes round."""
    poses = _poses(scene)
    targets = {"b": Pose2D(0.05, 0.3, 0.0)}
    plain = plan_all(scene, poses, targets)
    assert [(m.object, m.kind) for m in plain] == [("b", "place")]
    cfg = PlannerConfig(apart_m=0.15)
    kept = plan_all(scene, poses, targets, cfg, apart={"b": {"c"}})
    assert kept != plain and kept[-1].object in ("b", "c")
    assert any(m.object == "c" for m in kept) or any(m.kind == "via" for m in kept)
    assert plan_all(scene, poses, targets, cfg, apart={"a": {"c"}}) == plain  # only b's own moves
    with pytest.raises(PlanningError):  # c may not move and no way round keeps 15 cm from it
        plan_all(scene, poses, targets, PlannerConfig(apart_m=0.15, detours=False), fixed={"c"}, apart={"b": {"c"}})

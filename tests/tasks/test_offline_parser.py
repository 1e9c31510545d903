"""The offline parser: one case per phrase type, several goals, context, errors (nothing moves here)."""

from __future__ import annotations

import math
import re

import pytest

from hardware.errors import ConfigError, RegistryError
from hardware.geometry import Pose2D
from tasks import ClarificationError, SceneState, available_parsers, get_parser, parse_command


def _goal(gs, i=0):
    g = gs.goals[i]
    return g.object, round(g.x, 3), round(g.y, 3), round(g.yaw_deg, 1)


@pytest.mark.parametrize("text, expected", [
    ("push the book 10 cm forward", ("book", -0.05, -0.22, 0.0)),             # displacement, +x
    ("slide the book 5 cm to the right", ("book", -0.15, -0.27, 0.0)),       # right = -y
    ("move the large can 15 mm left", ("large can", 0.19, -0.185, 0.0)),     # mm
    ("move the lego 5 cm towards the robot", ("lego", -0.25, 0.2, 30.0)),    # -x, keeps yaw
    ("move the mouse to the left", ("mouse", 0.05, 0.26, 0.0)),              # default step 10 cm
    ("rotate the book by 45 degrees", ("book", -0.15, -0.22, 45.0)),
    ("turn the keyboard 10 degrees clockwise", ("keyboard", 0.05, 0.0, -10.0)),
    ("rotate the lego to 0 degrees", ("lego", -0.2, 0.2, 0.0)),               # absolute yaw
    ("rotate the book a quarter turn", ("book", -0.15, -0.22, 90.0)),
    ("move the book to region 1", ("book", 0.38, 0.28, 0.0)),
    ("move the large can to the second region", ("large can", 0.38, -0.28, 0.0)),
    ("move the large can behind the keyboard", ("large can", 0.34, 0.0, 0.0)),  # 0.22 + 0.05 + 2 cm gap
    ("put the small can in front of the keyboard", ("small can", -0.223, 0.0, 0.0)),
    ("put the small can between the large can and the book", ("small can", 0.02, -0.21, 0.0)),
    ("put the mouse at (0.35, 0.15)", ("mouse", 0.35, 0.15, 0.0)),
    ("hand the small can to the person", ("small can", 0.437, 0.0, 0.0)),      # 3 cm inside the far edge
])
def test_phrase_types(desk_state, text, expected):
    gs = parse_command(text, desk_state)
    assert len(gs.goals) == 1
    obj, x, y, yaw = _goal(gs)
    assert obj == expected[0]
    assert x == pytest.approx(expected[1], abs=0.002) and y == pytest.approx(expected[2], abs=0.002)
    assert yaw == pytest.approx(expected[3], abs=0.5)
    assert gs.goals[0].explanation


def test_face_the_person(desk_state):
    g = parse_command("turn the book to face the person", desk_state).goals[0]
    assert g.yaw == pytest.approx(math.atan2(0.0 + 0.22, 0.70 + 0.15))
    assert (g.x, g.y) == (-0.15, -0.22)


def test_next_to_takes_a_free_side(desk_state):
    g = parse_command("put the large can next to the small can", desk_state).goals[0]
    # right and in front of the small can are taken by the keyboard and the mouse: behind it, 10.3 cm further
    assert (round(g.x, 3), round(g.y, 3)) == (0.303, 0.2)


def test_no_room_is_a_config_error(desk_state):
    with pytest.raises(ConfigError, match="no free place for 'small can' on the left side of 'large can'"):
        parse_command("place the small can to the left of the large can", desk_state)
    with pytest.raises(ConfigError, match="would overlap large can"):
        parse_command("move the book to x 0.1 y -0.25", desk_state)


def test_several_goals_and_it(desk_state):
    gs = parse_command("move the book to region 1 and then rotate it by 90 degrees", desk_state)
    assert [_goal(gs, i) for i in range(2)] == [("book", 0.38, 0.28, 0.0), ("book", 0.38, 0.28, 90.0)]
    gs = parse_command("move the small can to region 1 and the large can to region 2", desk_state)
    assert [g.object for g in gs.goals] == ["small can", "large can"]
    # without the second article the second move is still there (it was dropped silently)
    gs = parse_command("move the small can to region 1 and large can to region 2", desk_state)
    assert [g.object for g in gs.goals] == ["small can", "large can"]


def test_put_it_back_uses_the_previous_pose(desk):
    state = SceneState(desk)
    state.record_move("book", Pose2D(0.0, -0.25, 0.0))
    assert _goal(parse_command("put it back", state)) == ("book", -0.15, -0.22, 0.0)
    assert _goal(parse_command("put the book back where it was", state)) == ("book", -0.15, -0.22, 0.0)
    # "back" with a distance is a displacement towards the robot
    assert _goal(parse_command("move the book 5 cm back", state)) == ("book", -0.05, -0.25, 0.0)


def test_sorting_by_size(desk_state):
    gs = parse_command("sort the cans by size", desk_state)
    assert [(g.object, round(g.x, 2), round(g.y, 2)) for g in gs.goals] == [
        ("large can", 0.38, 0.28), ("small can", 0.38, -0.28)]


@pytest.mark.parametrize("text, message", [
    ("move the can to region 1", "which can? candidates: large can, small can"),
    ("move the book to region 7", "regions in scene 'dexmove_desk': region 1, region 2"),
    ("move the book", "where should book go"),
    ("make coffee", "start with an action"),
    ("turn the keyboard", "rotate keyboard by how much"),
    ("", "the command is empty"),
])
def test_clarifications(desk_state, text, message):
    with pytest.raises(ClarificationError, match=re.escape(message)):
        parse_command(text, desk_state)


def test_handover_by_a_part(workshop_state):
    g = parse_command("hand the screwdriver to alice handle first", workshop_state).goals[0]
    # the handle (-6 cm along the tool) points at alice (+y): yaw -90 deg, pushed 3 cm inside the left edge
    assert (g.object, round(g.x, 3), round(g.y, 3), round(g.yaw_deg)) == ("screwdriver", 0.0, 0.28, -90)
    with pytest.raises(ClarificationError, match="which person\\? candidates: alice, bob"):
        parse_command("put the grip of the electric drill into the person's hand", workshop_state)
    with pytest.raises(ClarificationError, match="no part 'blade'; its parts: handle, grip, tip"):
        parse_command("hand the screwdriver to alice by its blade", workshop_state)


def test_the_same_text_gives_the_same_goals(workshop_state):
    a = parse_command("give the drill to bob by the handle", workshop_state)
    b = parse_command("give the drill to bob by the handle", workshop_state)
    assert a == b


def test_parser_registry():
    assert {"offline", "llm"} <= set(available_parsers())
    with pytest.raises(RegistryError, match="unknown goal parser 'magic'; known: llm, offline"):
        get_parser("magic")

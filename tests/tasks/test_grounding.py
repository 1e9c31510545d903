"""Object grounding: names, aliases, colours, shapes, sizes, pronouns, fuzzy matches, clarifications."""

from __future__ import annotations

import pytest

from hardware.errors import ConfigError
from tasks import ClarificationError, SceneState
from tasks.parsing.grounding import ground_object, ground_objects


@pytest.mark.parametrize("phrase, name", [
    ("the keyboard", "keyboard"),
    ("the novel", "book"),                 # alias
    ("the blue book", "book"),             # colour agrees with the name
    ("the big can", "large can"),          # alias with a size word
    ("the larger can", "large can"),       # size comparative among cans
    ("the smallest can", "small can"),
    ("the green one", "small can"),        # colour only
    ("the black object", "keyboard"),
    ("the grey thing", "mouse"),           # exact colour beats the loose family (silver)
    ("the red object", "lego"),
    ("the rectangular blue thing", "book"),  # shape + colour
])
def test_lexical_references(desk_state, phrase, name):
    assert ground_object(phrase, desk_state).name == name


@pytest.mark.parametrize("phrase, name", [("the paperback", "book"), ("the toy bricks", "lego"),
                                          ("the trackpad", "mouse")])
def test_fuzzy_references_use_the_embedding_model(desk_state, phrase, name):
    assert ground_object(phrase, desk_state).name == name


def test_fuzzy_is_deterministic(desk_state):
    first = [ground_object("the paperback", desk_state).name for _ in range(3)]
    assert first == ["book"] * 3


@pytest.mark.parametrize("phrase, candidates", [
    ("the can", ["large can", "small can"]),
    ("the cylinder", ["large can", "small can"]),
    ("the tin can", ["large can", "small can"]),  # fuzzy among the cans cannot decide
])
def test_ambiguous_references_name_the_candidates(desk_state, phrase, candidates):
    with pytest.raises(ClarificationError) as info:
        ground_object(phrase, desk_state)
    assert sorted(info.value.candidates) == candidates
    assert "candidates: " + ", ".join(candidates) in str(info.value)
    assert isinstance(info.value, ConfigError)  # the CLI maps it to exit 2


def test_unknown_reference_lists_the_scene(desk_state):
    with pytest.raises(ClarificationError, match="unknown object 'piano'; objects in scene 'dexmove_desk': lego"):
        ground_object("the piano", desk_state)


def test_contradicting_colour_is_a_clarification(desk_state):
    with pytest.raises(ClarificationError, match="book is blue"):
        ground_object("the red book", desk_state)


def test_pronouns_and_the_smaller_one(desk):
    state = SceneState(desk, last_object="large can")
    assert ground_object("it", state).name == "large can"
    assert ground_object("the smaller one", state).name == "small can"  # among the last object's category
    with pytest.raises(ClarificationError, match="what does 'it' refer to"):
        ground_object("it", SceneState(desk))


def test_plural_references(desk_state):
    assert {o.name for o in ground_objects("the cans", desk_state, plural_ok=True)} == {"large can", "small can"}
    assert len(ground_objects("everything", desk_state, plural_ok=True)) == 6

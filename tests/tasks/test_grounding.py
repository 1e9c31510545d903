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


@pytest.mark.parametrize("phrase, nearest", [("the paperback", "book"), ("the trackpad", "mouse"),
                                             ("the laptop", "keyboard"), ("the mug", None)])
def test_a_semantic_neighbour_is_a_question_never_a_substitution(desk_state, phrase, nearest):
    """A word the desk does not have is never mapped to another object: the embedding model only ranks the
    candidates of the question."""
    with pytest.raises(ClarificationError) as info:
        ground_object(phrase, desk_state)
    assert "did you mean" in str(info.value) and len(info.value.candidates) == 3
    if nearest is not None:
        assert info.value.candidates[0] == nearest
    assert isinstance(info.value, ConfigError)  # exit 2: nothing moves


def test_the_question_is_deterministic(desk_state):
    asked = []
    for _ in range(3):
        with pytest.raises(ClarificationError) as info:
            ground_object("the paperback", desk_state)
        asked.append(info.value.candidates)
    assert asked == [asked[0]] * 3


@pytest.mark.parametrize("phrase, name", [("the bok", "book"), ("the keybaord", "keyboard"), ("the mosue", "mouse"),
                                          ("the novle", "book")])
def test_a_misspelled_name_resolves_and_says_did_you_mean(desk_state, phrase, name):
    desk_state.notes.clear()
    assert ground_object(phrase, desk_state).name == name
    assert desk_state.notes == [f"did you mean {name!r}? ({phrase.split()[-1]!r} was read as {name!r})"]


def test_a_spelling_near_two_names_is_a_question(desk):
    from hardware.scene.schema import BoxObject

    two = desk.model_copy(update={"objects": [
        BoxObject(name="cap", mass=0.1, size=(0.05, 0.05, 0.05), pose=(0.0, 0.1, 0.0)),
        BoxObject(name="cup", mass=0.1, size=(0.05, 0.05, 0.05), pose=(0.0, -0.1, 0.0))]})
    with pytest.raises(ClarificationError):
        ground_object("the cep", SceneState(two))


def test_extra_words_beside_a_known_name_are_ignored(desk_state):
    assert ground_object("the computer keyboard", desk_state).name == "keyboard"
    assert ground_object("the toy bricks", desk_state).name == "lego"  # "toy" is the lego's category


@pytest.mark.parametrize("phrase, candidates", [
    ("the can", ["large can", "small can"]),
    ("the cylinder", ["large can", "small can"]),
    ("the tin can", ["large can", "small can"]),  # "can" names both; "tin" does not decide
])
def test_ambiguous_references_name_the_candidates(desk_state, phrase, candidates):
    with pytest.raises(ClarificationError) as info:
        ground_object(phrase, desk_state)
    assert sorted(info.value.candidates) == candidates
    assert "candidates: " + ", ".join(candidates) in str(info.value)
    assert isinstance(info.value, ConfigError)  # the CLI maps it to exit 2


def test_unknown_reference_lists_the_scene(desk_state):
    with pytest.raises(ClarificationError, match="no 'piano' on this desk.*objects in scene 'dexmove_desk': lego"):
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

"""Completion of scene names and meta commands; the command history."""

from __future__ import annotations

import asyncio

from dexmove_app.rig import load_scene_arg
from dexmove_app.tui.app import META_COMMANDS
from dexmove_app.tui.completion import CommandHistory, NameCompleter, SceneSuggester, scene_names


def test_scene_names_include_aliases_regions_people():
    names = scene_names(load_scene_arg("default"))
    assert {"book", "novel", "large can", "big can", "region 1", "region 2", "person"} <= set(names)


def test_completes_the_trailing_words():
    c = NameCompleter(scene_names(load_scene_arg("default")), META_COMMANDS)
    assert c.complete("move the lar") == "move the large can"
    assert c.complete("move the large c") == "move the large can"
    assert c.complete("put the book in reg") == "put the book in region 1"
    assert c.complete("hand it to the per") == "hand it to the person"
    assert c.complete("Move the NOV") == "Move the NOVel"  # keeps what was typed, appends the rest
    assert c.complete("move the book ") is None and c.complete("") is None
    assert c.complete("move the zebra") is None
    assert c.complete(":lay") == ":layout" and c.complete(":t") == ":tidy" and c.complete(":layout") is None
    assert c.candidates("region") == ["region 1", "region 2"]


def test_suggester_uses_the_completer():
    s = SceneSuggester(NameCompleter(["small can"]))
    assert asyncio.run(s.get_suggestion("push the sm")) == "push the small can"


def test_history_walks_like_a_shell():
    h = CommandHistory()
    for cmd in ["a", "b", "b", "c"]:
        h.add(cmd)
    assert h.entries == ["a", "b", "c"]  # a repeat is stored once
    assert h.older("draft") == "c" and h.older("c") == "b" and h.older("b") == "a" and h.older("a") == "a"
    assert h.newer() == "b" and h.newer() == "c" and h.newer() == "draft"
    h.add("  ")
    assert h.entries == ["a", "b", "c"]

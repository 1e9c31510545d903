"""The ``landmarks`` field of scene objects (named parts such as a grip), used by the handover task."""

from __future__ import annotations

import pytest

from hardware.errors import SceneError
from hardware.scene import builtin_scenes, load_scene, load_scene_text

SCENE = """\
name: t
table: {size: [1.0, 0.8]}
objects:
  - name: drill
    shape: box
    size: [0.2, 0.06, 0.06]
    mass: 0.5
    pose: [0, 0, 0]
    landmarks:
      - {name: grip, pos: [-0.05, -0.03], aliases: [handle]}
"""


def test_landmarks_load_and_resolve_by_alias():
    obj = load_scene_text(SCENE).object("drill")
    assert obj.landmark("handle").name == "grip" and obj.landmark("GRIP").pos == (-0.05, -0.03)
    with pytest.raises(KeyError, match="no landmark named 'chuck'.*known: 'grip', 'handle'"):
        obj.landmark("chuck")


@pytest.mark.parametrize("edit, message", [
    ("aliases: [handle]", "aliases: [grip]"),
    ("pos: [-0.05, -0.03]", "pos: [-0.05]"),
])
def test_bad_landmarks_are_rejected(edit, message):
    with pytest.raises(SceneError):
        load_scene_text(SCENE.replace(edit, message))


def test_every_builtin_scene_still_loads():
    for path in builtin_scenes().values():
        load_scene(path)
    assert load_scene(builtin_scenes()["workshop"]).object("drill").landmark("grip")

"""Shared helpers for the scene-file tests."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]
DEMO_DESK = REPO / "examples" / "scenes" / "demo_desk.yaml"
MUG = REPO / "examples" / "scenes" / "meshes" / "mug.obj"

#: A small valid scene; tests edit it with str.replace. Line numbers are referred to by tests.
BASE_SCENE = """\
name: test_desk
table:
  size: [1.0, 0.8]
objects:
  - name: book
    shape: box
    size: [0.2, 0.1, 0.03]
    mass: 0.5
    pose: [0.0, 0.0, 0]
  - name: can
    shape: cylinder
    size: [0.03, 0.1]
    mass: 0.2
    pose: [0.3, 0.2, 0]
"""


@pytest.fixture
def write_scene(tmp_path: Path) -> Callable[[str], Path]:
    """Write scene text to ``tmp_path/scene.yaml`` (with the mug mesh next to it) and return the path."""

    def write(text: str, name: str = "scene.yaml") -> Path:
        (tmp_path / "meshes").mkdir(exist_ok=True)
        (tmp_path / "meshes" / "mug.obj").write_bytes(MUG.read_bytes())
        path = tmp_path / name
        path.write_text(text)
        return path

    return write

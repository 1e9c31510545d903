"""Shared fixtures for the task-layer tests: the built-in scenes and scene states."""

from __future__ import annotations

import pytest

from hardware.scene import load_scene, resolve_scene
from tasks import SceneState


@pytest.fixture(scope="session")
def desk():
    return load_scene(resolve_scene("default"))


@pytest.fixture(scope="session")
def workshop():
    return load_scene(resolve_scene("workshop"))


@pytest.fixture
def desk_state(desk):
    return SceneState(desk)


@pytest.fixture
def workshop_state(workshop):
    return SceneState(workshop)

"""A simulated TUI session on the default scene with the single-contact pushing skill (fast: model
perception, no cameras)."""

from __future__ import annotations

import pytest

from dexmove_app.tui import SessionConfig, TuiSession


@pytest.fixture
def make_session():
    made = []

    def make(**overrides):
        cfg = {"skill": "single_contact_push", "sim_speed": 0.0, "perception": "model", **overrides}
        s = TuiSession(SessionConfig(**cfg))
        made.append(s)
        return s

    yield make
    for s in made:
        s.close()

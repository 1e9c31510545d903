"""Every driver test must leave no driver thread behind (they all stop on close())."""

from __future__ import annotations

import threading
import time

import pytest

DRIVER_THREAD_PREFIXES = ("allegro-", "safety-monitor")


@pytest.fixture(autouse=True)
def no_thread_left_behind():
    yield
    deadline = time.monotonic() + 1.0
    while True:
        alive = [t.name for t in threading.enumerate() if t.name.startswith(DRIVER_THREAD_PREFIXES) and t.is_alive()]
        if not alive or time.monotonic() > deadline:
            break
        time.sleep(0.01)
    assert not alive, f"driver threads still running after the test: {alive}"

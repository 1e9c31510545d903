"""Session-wide test setup.

* ``MUJOCO_GL`` defaults to ``egl`` before anything imports mujoco (MuJoCo reads it once, at import).
* Tests marked ``render`` are skipped when the configured offscreen backend does not work here; the
  backend is probed once per test process, in a subprocess, only if such a test was collected.
  With ``DEXMOVE_REQUIRE_RENDER=1`` (set by CI) a broken backend is an error instead of a skip.
* Tests marked ``hardware`` are skipped unless ``DEXMOVE_HARDWARE_CONFIG`` names a rig config.
* The machine-wide e-stop latch (``hardware.estop.MACHINE_ESTOP_FILE``) is a file in each test's own
  temporary folder, so a test that sets it never stops another test's rig (or the lab's).
"""

from __future__ import annotations

import functools
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest  # noqa: E402


@functools.cache
def _render_skip_reason() -> str | None:
    """None if offscreen rendering works with the configured MUJOCO_GL, else why not (probed once)."""
    from dexmove_app.doctor import RENDER_BACKENDS, probe_render_backend

    backend = os.environ["MUJOCO_GL"]
    probe = probe_render_backend(backend)
    if probe["ok"]:
        return None
    working = [b for b in RENDER_BACKENDS if b != backend and probe_render_backend(b)["ok"]]
    hint = (
        f"; MUJOCO_GL={working[0]} works here"
        if working
        else "; run `bash install.sh` for libegl1/libosmesa6"
    )
    return f"offscreen rendering with MUJOCO_GL={backend} does not work: {probe['error']}{hint}"


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    hardware_config = os.environ.get("DEXMOVE_HARDWARE_CONFIG")
    skip_hardware = pytest.mark.skip(
        reason="real hardware: set DEXMOVE_HARDWARE_CONFIG to a rig config to run"
    )
    for item in items:
        # markers, not item.keywords: keywords also hold path names such as the tests/hardware/ folder
        if item.get_closest_marker("hardware") is not None and not hardware_config:
            item.add_marker(skip_hardware)
        if item.get_closest_marker("render") is not None:
            reason = _render_skip_reason()
            if reason is not None and os.environ.get("DEXMOVE_REQUIRE_RENDER"):
                raise pytest.UsageError(f"DEXMOVE_REQUIRE_RENDER is set but {reason}")
            if reason is not None:
                item.add_marker(pytest.mark.skip(reason=reason))


@pytest.fixture()
def sim():
    """A connected simulated rig on the built-in scene, without cameras and with the exact tracker:
    ``(world, rig)``. The rig is closed (and so stopped) when the test ends."""
    from hardware.sim import SimRigSettings, build_sim_rig

    world, rig = build_sim_rig(SimRigSettings(perception="model", tracker="exact"))
    with rig:
        yield world, rig


@pytest.fixture(autouse=True)
def _machine_estop_in_tmp(tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch):
    from hardware import estop

    monkeypatch.setattr(estop, "MACHINE_ESTOP_FILE", tmp_path_factory.mktemp("estop") / "machine-estop.json")

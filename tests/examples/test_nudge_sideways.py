"""The example plugin package ``examples/nudge_sideways``: installed with pip into a folder of its own, found
through its entry point, run in the simulator with a sub-skill whose events nest under it."""

from __future__ import annotations

import importlib
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import skills.base as skills_base
from skills import CancelToken, available_skills, get_skill
from skills.plugins import find_plugin

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "nudge_sideways"


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """``pip install --no-deps --no-build-isolation --target SITE`` of a copy of the example (pip builds
    in the source folder), SITE on sys.path; uninstalled from this process afterwards."""
    root = tmp_path_factory.mktemp("nudge")
    src, site = root / "src", root / "site"
    shutil.copytree(EXAMPLE, src, ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__"))
    proc = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "--no-build-isolation", "--quiet",
                           "--target", str(site), str(src)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    sys.path.insert(0, str(site))
    importlib.invalidate_caches()
    yield site
    sys.path.remove(str(site))
    skills_base._REGISTRY.pop("nudge_sideways", None)
    for name in [m for m in sys.modules if m == "nudge_sideways" or m.startswith("nudge_sideways.")]:
        del sys.modules[name]


def test_the_installed_package_declares_the_skill(installed) -> None:
    plugin = find_plugin("dexmove.skills", "nudge_sideways")
    assert plugin is not None and plugin.value == "nudge_sideways.skill:NudgeSideways"
    assert plugin.dist == "dexmove-nudge-sideways 0.1.0"
    assert "nudge_sideways" in available_skills()
    assert Path(importlib.import_module("nudge_sideways").__file__).is_relative_to(installed)


@pytest.mark.parametrize("distance_m", [0.06, -0.05])
def test_nudge_moves_the_object_sideways_through_a_nested_sub_skill(installed, sim, distance_m) -> None:
    world, rig = sim
    start = world.object_pose("book").to_pose2d()
    events = []
    skill = get_skill("nudge_sideways", via="single_contact_push", timeout_s=20.0)
    res = skill.run(rig, {"object": "book", "distance_m": distance_m}, events=events.append)
    end = world.object_pose("book").to_pose2d()
    assert res.success, res.message
    assert end.y - start.y == pytest.approx(distance_m, abs=0.012)  # the pusher's tolerance: 1 cm
    assert abs(end.x - start.x) < 0.012 and abs(end.yaw - start.yaw) < 0.06
    assert res.metrics["sideways_m"] == pytest.approx(end.y - start.y, abs=2e-3)  # tracked vs true pose
    own = [(e.kind, e.data.get("phase")) for e in events if e.skill == "nudge_sideways"]
    assert own[0] == ("start", None) and own[-1] == ("done", None)
    assert ("phase", "perceive") in own and ("phase", "verify") in own
    nested = [e for e in events if e.skill == "nudge_sideways/single_contact_push"]
    assert nested[0].kind == "start" and nested[-1].kind == "done"
    assert sum(e.kind == "step" for e in nested) > 30
    assert nested[0].data["goal"]["y"] == pytest.approx(start.y + distance_m, abs=1e-6)
    assert {e.path for e in events} == {("nudge_sideways",), ("nudge_sideways", "single_contact_push")}


def test_nudge_with_the_dexmove_skill_by_default(installed, sim) -> None:
    world, rig = sim
    start = world.object_pose("book").to_pose2d()
    events = []
    res = get_skill("nudge_sideways").run(rig, {"object": "book", "distance_m": 0.06}, events=events.append)
    assert res.success and res.metrics["sub_skill"] == "move_object_to_pose", res.message
    assert world.object_pose("book").to_pose2d().y - start.y == pytest.approx(0.06, abs=0.012)
    phases = [e.data["phase"] for e in events if e.kind == "phase" and e.skill == "nudge_sideways/move_object_to_pose"]
    assert phases[0] == "perceive" and {"contact", "push"} <= set(phases)


def test_cancelling_the_nudge_stops_its_sub_skill(installed, sim) -> None:
    world, rig = sim
    token = CancelToken()
    steps = []

    def on_event(e):
        if e.kind == "step":
            steps.append(e.skill)
            if len(steps) == 5:
                token.cancel("operator pressed stop")

    res = get_skill("nudge_sideways", via="single_contact_push").run(
        rig, {"object": "book", "distance_m": 0.05}, events=on_event, cancel=token)
    assert res.status == "cancelled" and "operator pressed stop" in res.message
    assert len(steps) == 5 and set(steps) == {"nudge_sideways/single_contact_push"}
    assert rig.arm.stopped


def test_bad_nudges_are_refused_before_anything_moves(installed, sim) -> None:
    from hardware.errors import ConfigError

    world, rig = sim
    t0 = world.time
    with pytest.raises(ConfigError, match="distance_m must be non-zero and at most 0.3 m"):
        get_skill("nudge_sideways").run(rig, {"object": "book", "distance_m": 0.5})
    with pytest.raises(ConfigError, match="unknown object 'piano'"):
        get_skill("nudge_sideways").run(rig, {"object": "piano", "distance_m": 0.05})
    with pytest.raises(ConfigError, match="via must be one of"):
        get_skill("nudge_sideways", via="teleport")
    assert world.time == t0

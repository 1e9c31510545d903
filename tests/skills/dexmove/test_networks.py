"""The DexMove skill with the shipped checkpoints (dexmove/checkpoints): a short episode in sim."""

from __future__ import annotations

import math
import os

import pytest

from hardware.errors import ConfigError, RegistryError
from skills import MoveGoal, get_skill
from skills.dexmove.networks import METHODS, default_checkpoint_dir, load_planners


@pytest.fixture(scope="module")
def skill():
    return get_skill("move_object_to_pose", max_time_s=4.0, max_recoveries=0)


def test_every_method_loads_from_the_shipped_checkpoints():
    root = default_checkpoint_dir()
    for method in METHODS:
        contact, force, policy = load_planners(method, root)
        assert hasattr(contact, "propose") and hasattr(force, "plan") and hasattr(policy, "predict")
    get_skill("move_object_to_pose", method="open_loop")  # the trajectory library ships too
    with pytest.raises(RegistryError, match="known methods"):
        load_planners("telepathy", root)


def test_networks_are_loaded_once_per_process_and_reloaded_when_the_file_changes(tmp_path):
    import shutil

    root = default_checkpoint_dir()
    assert load_planners("dexmove", root)[2].net is load_planners("dexmove", root)[2].net
    copy = tmp_path / "ck"
    shutil.copytree(root, copy)
    first = load_planners("dexmove", copy)[2].net
    weights = copy / "policy" / "weights.safetensors"
    weights.write_bytes(weights.read_bytes())  # a new file version (a retrained network)
    os.utime(weights, ns=(weights.stat().st_atime_ns, weights.stat().st_mtime_ns + 10**9))
    assert load_planners("dexmove", copy)[2].net is not first


def test_a_short_episode_moves_the_book_towards_its_target(sim, skill):
    world, rig = sim
    pose = world.object_pose("book")
    x, y, yaw = float(pose.position[0]), float(pose.position[1]), pose.yaw
    goal = MoveGoal(object="book", x=x + 0.10 * math.cos(yaw), y=y + 0.10 * math.sin(yaw), yaw=yaw)
    res = skill.run(rig, goal)
    end = world.object_pose("book").position[:2]
    before = math.hypot(goal.x - x, goal.y - y)
    after = math.hypot(goal.x - end[0], goal.y - end[1])
    assert res.status in ("succeeded", "failed") and res.metrics["chunks"] >= 3
    assert after < before - 0.03, f"the book did not move towards its target: {before:.3f} -> {after:.3f} m"
    assert max(res.metrics["contact_fraction"]) > 0.3


def test_absent_checkpoints_are_a_clear_error_of_their_own_kind(tmp_path):
    from dexmove.errors import CheckpointsAbsent

    with pytest.raises(CheckpointsAbsent, match=r"the dexmove checkpoints \(contact, tafonet, policy\) are not installed"):
        get_skill("move_object_to_pose", checkpoint_dir=str(tmp_path))


def test_a_partial_install_is_damaged_not_absent(tmp_path):
    import shutil

    from dexmove.errors import CheckpointsAbsent
    from skills.dexmove.networks import default_checkpoint_dir

    shutil.copytree(default_checkpoint_dir() / "contact", tmp_path / "contact")
    with pytest.raises(ConfigError, match=r"checkpoint\(s\) \['tafonet', 'policy'\] of dexmove missing") as err:
        get_skill("move_object_to_pose", checkpoint_dir=str(tmp_path))
    assert not isinstance(err.value, CheckpointsAbsent)

import numpy as np
import pytest

from dexmove_app.dryrun import DryRunConfig, run_dryrun
from hardware.allegro import (
    FINGERS_DOWN_QUAT,
    PUSH_POSTURE_RAD,
    PUSH_POSTURE_TIP_DROP_M,
    PUSH_POSTURE_TIP_FORWARD_M,
)
from hardware.errors import ConfigError
from hardware.geometry import Pose3D
from hardware.scene import load_default_scene
from hardware.sim import SimRigSettings, SimWorld, WorldConfig, build_sim_rig


def test_push_posture_offsets_match_the_hand_model():
    w = SimWorld(load_default_scene(), WorldConfig(home_hand_rad=tuple(PUSH_POSTURE_RAD)))
    w.teleport_wrist(Pose3D(np.array([0.0, 0.0, 0.5]), FINGERS_DOWN_QUAT))
    w.advance(0.5)
    rel = w.tip_positions()[:3] - w.wrist_pose().position
    assert np.allclose(rel[:, 0], PUSH_POSTURE_TIP_FORWARD_M, atol=0.003)
    assert np.allclose(-rel[:, 2], PUSH_POSTURE_TIP_DROP_M, atol=0.003)


def test_dryrun_pushes_the_book_about_the_commanded_distance():
    world, rig = build_sim_rig(SimRigSettings(perception="model"))
    phases = []
    with rig:
        res = run_dryrun(rig, world.scene, DryRunConfig(push_m=0.10), lambda p, i: phases.append(p))
    assert phases == ["approach", "descend", "push", "retreat", "done"]
    assert res.moved
    assert 0.07 < res.displacement_m < 0.13, res
    end, start = np.array(res.end_xy_yaw), np.array(res.start_xy_yaw)
    assert end[0] - start[0] > 0.07 and abs(end[1] - start[1]) < 0.02  # pushed along +x
    assert min(res.contact_fraction_per_finger[:3]) > 0.3  # index, middle, ring touched it
    assert max(res.max_depth_mm_per_finger[:3]) > 0.2


def test_dryrun_rejects_unknown_object_without_moving():
    world, rig = build_sim_rig(SimRigSettings(perception="model"))
    before = world.commanded_wrist_pose().position.copy()
    with rig, pytest.raises(ConfigError, match="unknown object 'teapot'.*book"):
        run_dryrun(rig, world.scene, DryRunConfig(object="teapot"))
    assert np.allclose(world.commanded_wrist_pose().position, before)
    assert world.time == 0.0

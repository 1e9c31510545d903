"""Eq. (3) no-slip rigidity, eq. (4)-(5) force surrogate and augmentation, paths and targets."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dexmove.synthesis.config import ObjectSourceConfig, TargetConfig
from dexmove.synthesis.directions import Direction
from dexmove.synthesis.instances import TABLE_SIZE_M, draw_instance
from dexmove.synthesis.trajectory import (
    Target,
    augment,
    force_surrogate,
    min_jerk,
    object_path,
    rigid_tips,
    rotate_normals,
    sample_target,
)
from hardware.geometry import rot_z


@pytest.fixture(scope="module")
def book():
    rng = np.random.default_rng(3)
    inst = draw_instance(rng, ObjectSourceConfig(scene="default", procedural_fraction=0.0))
    while inst.obj.shape != "box":
        inst = draw_instance(rng, ObjectSourceConfig(scene="default", procedural_fraction=0.0))
    return inst


def test_rigid_tips_keep_each_offset_fixed_in_the_object_frame():
    rng = np.random.default_rng(0)
    tips0 = rng.uniform(-0.1, 0.1, (4, 3)) + [0.0, 0.0, 0.05]
    obj0, yaw0 = np.array([0.02, -0.01]), 0.3
    path = np.column_stack([np.linspace(0.02, 0.3, 25), np.linspace(-0.01, 0.1, 25), yaw0 + np.linspace(0, 1.4, 25)])
    tips = rigid_tips(path, tips0, obj0, yaw0)
    assert tips.shape == (25, 4, 3)
    rel0 = tips0 - [*obj0, 0.0]
    for t in range(25):
        local = (tips[t] - [path[t, 0], path[t, 1], 0.0]) @ rot_z(path[t, 2] - yaw0)  # back into frame 0
        np.testing.assert_allclose(local, rel0, atol=1e-12)
        # a rigid motion keeps all pairwise distances
        d = np.linalg.norm(tips[t][:, None] - tips[t][None], axis=2)
        np.testing.assert_allclose(d, np.linalg.norm(tips0[:, None] - tips0[None], axis=2), atol=1e-12)
    np.testing.assert_allclose(tips[0], tips0, atol=1e-12)


def test_augmentation_along_the_normal_changes_the_force_monotonically(book):
    inst = book
    # a fingertip cap touching the middle of the box's -x face (object frame), turned to the table frame
    half = np.asarray(inst.obj.size) / 2
    local = np.array([[-half[0] - 0.012, 0.0, 0.0]])
    c, s = math.cos(inst.yaw_rad), math.sin(inst.yaw_rad)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    tip = local @ R.T + [0, 0, inst.rest_z_m]
    normal = np.array([[-1.0, 0.0, 0.0]]) @ R.T
    path = np.array([[0.0, 0.0, inst.yaw_rad], [0.1, 0.05, inst.yaw_rad + 0.5]])
    tips = rigid_tips(path, np.repeat(tip, 4, 0), np.zeros(2), inst.yaw_rad)
    normals = rotate_normals(path, np.repeat(normal, 4, 0), inst.yaw_rad)
    depths = np.array([0.0, 0.0005, 0.001, 0.002, 0.004])
    G = np.array([force_surrogate(inst, path, augment(tips, normals, np.full((2, 4), g))) for g in depths])
    assert G.shape == (5, 2, 4)
    assert np.all(np.diff(G, axis=0) > 0), G[:, 0, 0]
    np.testing.assert_allclose(G[:, :, 0], np.repeat(depths[:, None], 2, 1), atol=1e-9)  # eq. 4 = the press
    # moving away from the surface (negative press) gives no force
    assert np.all(force_surrogate(inst, path, augment(tips, normals, np.full((2, 4), -0.003))) == 0)


def test_min_jerk_and_object_path(book):
    s = min_jerk(31)
    assert s[0] == 0 and s[-1] == pytest.approx(1.0) and np.all(np.diff(s) >= 0)
    cfg = TargetConfig()
    target = Target(direction=0.5, distance_m=0.3, yaw_change_rad=-0.8, offset=np.zeros(2))
    path = object_path(book, target, cfg)
    assert path.shape[1] == 3
    np.testing.assert_allclose(path[-1, :2], 0.3 * np.array([math.cos(0.5), math.sin(0.5)]), atol=1e-12)
    assert path[-1, 2] == pytest.approx(book.yaw_rad - 0.8)
    np.testing.assert_allclose(path[-cfg.settle_frames:], np.repeat(path[-1:], cfg.settle_frames, 0))
    # the eased path's peak speed stays under the configured peak (a point 0.2 m from the centre)
    step = np.linalg.norm(np.diff(path[:, :2], axis=0), axis=1) + 0.2 * np.abs(np.diff(path[:, 2]))
    assert step.max() * 30 <= cfg.peak_speed_m_s * 1.01


def test_sampled_targets_fit_on_the_table_and_follow_admissible_directions(book):
    rng = np.random.default_rng(1)
    cfg = TargetConfig()
    dirs = [Direction(angle=1.0, yaw_rate=0.5, progress=0.9)]
    radius = float(np.max(np.linalg.norm(book.obj.local_footprint(), axis=1)))
    room = np.asarray(TABLE_SIZE_M) / 2 - radius - cfg.table_margin_m
    n = 0
    for _ in range(50):
        t = sample_target(rng, book, dirs, cfg)
        if t is None:
            continue
        n += 1
        assert abs(t.direction - 1.0) <= cfg.direction_jitter_rad + 1e-12
        assert cfg.distance_range_m[0] <= t.distance_m <= cfg.distance_range_m[1]
        assert abs(t.yaw_change_rad) <= cfg.max_yaw_rad + 1e-12
        for pose in (t.start(book), t.goal(book)):
            assert np.all(np.abs(pose.xy) <= room + 1e-9)
    assert n >= 25  # long pushes across the short side of the table do not always fit

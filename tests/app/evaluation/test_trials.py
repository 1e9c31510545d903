"""Trial generation: deterministic per (seed, object, index), inside the stated ranges, on the table."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dexmove_app.evaluation import TrialConfig, generate_trials, trial_for, trial_scene
from hardware.errors import ConfigError, RegistryError
from hardware.interfaces.arm import WorkspaceBounds
from hardware.scene import load_default_scene
from hardware.scene.polygon import polygon_distance


@pytest.fixture(scope="module")
def scene():
    return load_default_scene()


def test_trials_depend_only_on_seed_object_and_index(scene):
    a = generate_trials(scene, None, 3, seed=7)
    b = generate_trials(scene, None, 3, seed=7)
    assert [t.to_dict() for t in a] == [t.to_dict() for t in b]
    # the same trial whatever else is asked for: fewer trials, other objects, another order
    one = generate_trials(scene, ["book"], 1, seed=7)[0]
    assert one == next(t for t in a if t.key == "book/0")
    assert trial_for(scene, "novel", 2, 7) == next(t for t in a if t.key == "book/2")  # alias resolves
    assert generate_trials(scene, ["mouse", "book"], 2, seed=7)[2] == next(t for t in a if t.key == "book/0")
    # another seed gives other trials
    assert generate_trials(scene, ["book"], 1, seed=8)[0].start != one.start


def test_trials_respect_ranges_table_and_workspace(scene):
    cfg = TrialConfig()
    ws = WorkspaceBounds()
    hx, hy = scene.table.half_extents
    trials = generate_trials(scene, None, 8, seed=0, config=cfg)
    assert len(trials) == 8 * len(scene.objects)
    for t in trials:
        assert cfg.min_distance_m - 1e-9 <= t.distance_m <= cfg.max_distance_m + 1e-9
        assert cfg.min_yaw_change_deg - 1e-9 <= t.yaw_change_deg <= cfg.max_yaw_change_deg + 1e-9
        obj = scene.object(t.object)
        for pose in (t.start, t.target):
            outline = obj.footprint(pose)
            assert np.all(np.abs(outline[:, 0]) <= hx - cfg.margin_m + 1e-9)
            assert np.all(np.abs(outline[:, 1]) <= hy - cfg.margin_m + 1e-9)
        assert ws.lower_m[0] <= t.target.x <= ws.upper_m[0] and ws.lower_m[1] <= t.target.y <= ws.upper_m[1]
    dists = [t.distance_m for t in trials]
    assert max(dists) > 0.3 and min(dists) < 0.15  # the range is actually covered
    assert max(t.yaw_change_deg for t in trials) > 60


def test_clutter_keeps_clear_of_the_other_objects(scene):
    cfg = TrialConfig(clutter=True)
    for t in generate_trials(scene, ["book", "small can"], 4, seed=3, config=cfg):
        obj = scene.object(t.object)
        for other in scene.objects:
            if other.name != t.object:
                for pose in (t.start, t.target):
                    assert polygon_distance(obj.footprint(pose), other.footprint()) >= cfg.clearance_m - 1e-9


def test_trial_scene_alone_or_with_the_others(scene):
    t = trial_for(scene, "book", 0, 0)
    alone = trial_scene(scene, t)
    assert alone.object_names == ["book"]
    assert alone.object("book").pose2d.distance_to(t.start) < 1e-9
    assert abs(alone.object("book").pose2d.yaw_error_to(t.start)) < 1e-9
    full = trial_scene(scene, t, clutter=True)
    assert full.object_names == scene.object_names
    assert full.object("book").pose2d.distance_to(t.start) < 1e-9


def test_bad_requests_are_explained(scene):
    with pytest.raises(RegistryError, match="no object named 'teapot'"):
        generate_trials(scene, ["teapot"], 1, seed=0)
    with pytest.raises(ConfigError, match="trials must be >= 1"):
        generate_trials(scene, None, 0, seed=0)
    with pytest.raises(ConfigError, match="min_distance_m <= max_distance_m"):
        TrialConfig(min_distance_m=0.5, max_distance_m=0.1)
    with pytest.raises(ConfigError, match="does not fit"):
        trial_for(scene, "keyboard", 0, 0, TrialConfig(min_distance_m=0.9, max_distance_m=1.0, max_attempts=200))
    assert math.isfinite(trial_for(scene, "keyboard", 0, 0).distance_m)


def test_in_reach_trials_keep_the_whole_outline_within_the_arms_reach(scene):
    from dexmove_app.evaluation.trials import IN_REACH_M

    x, y, r = IN_REACH_M
    trials = generate_trials(scene, None, 4, seed=0, config=TrialConfig(reach_m=IN_REACH_M))
    for t in trials:
        obj = scene.object(t.object)
        for p in (t.start, t.target):
            outline = obj.footprint(p)
            assert np.all(np.hypot(outline[:, 0] - x, outline[:, 1] - y) <= r + 1e-9)
    # the long keyboard's centre stays farther back than the small can's can go
    far = {o: max(max(t.start.x, t.target.x) for t in trials if t.object == o) for o in ("keyboard", "small can")}
    assert far["keyboard"] < x + r - 0.135 / 2
    # the same random stream: a table trial that falls in reach is kept as it is, the others are redrawn
    table = {t.key: t for t in generate_trials(scene, None, 4, seed=0)}
    inside = [t for t in trials if t == table[t.key]]
    assert inside and len(inside) < len(trials)
    for bad in ((0.0, 0.0, 0.0), (0.0, float("nan"), 0.5), (0.0, 0.5)):
        with pytest.raises(ConfigError, match="reach_m"):
            TrialConfig(reach_m=bad)

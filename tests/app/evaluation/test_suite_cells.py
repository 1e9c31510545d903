"""Suite cells and trials without simulation: deterministic, identical across methods, binned, shared runs,
and the uneven-surface shims."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dexmove_app.evaluation.suite import RunSpec, SuiteConfig, trial_world_scene
from dexmove_app.evaluation.suite_tables import build_cells, plan
from dexmove_app.evaluation.trials import TrialConfig, generate_trials, split_trials, trial_for
from dexmove_app.rig import load_scene_arg
from hardware.errors import ConfigError, RegistryError
from hardware.scene.polygon import polygon_area
from hardware.scene.variants import ShimConfig, draw_shims

SCENE = load_scene_arg("default")


def test_split_trials_shares_a_cell_out_over_objects():
    trials = split_trials(SCENE, None, 30, seed=0)
    counts = {o: sum(t.object == o for t in trials) for o in SCENE.object_names}
    assert counts == dict.fromkeys(SCENE.object_names, 5)
    uneven = split_trials(SCENE, ["book", "mouse", "lego"], 7, seed=0)
    assert [t.key for t in uneven] == ["book/0", "book/1", "book/2", "mouse/0", "mouse/1", "lego/0", "lego/1"]
    # the same trials as the per-object generator draws: existing trials are unchanged
    assert split_trials(SCENE, ["book"], 3, seed=4) == generate_trials(SCENE, ["book"], 3, seed=4)
    assert uneven[3] == trial_for(SCENE, "mouse", 0, 0)
    with pytest.raises(ConfigError, match="trials must be >= 1"):
        split_trials(SCENE, None, 0, seed=0)


def test_trials_are_deterministic_and_identical_across_methods():
    a = RunSpec("single_contact_push", ("book", "large can"), 4, seed=3).make_trials(SCENE)
    b = RunSpec("dexmove", ("book", "large can"), 4, seed=3, tactile_noise_std=0.2).make_trials(SCENE)
    c = RunSpec("single_contact_push", ("book", "large can"), 4, seed=3).make_trials(SCENE)
    assert a == b == c
    assert RunSpec("single_contact_push", ("book",), 2, seed=4).make_trials(SCENE) != a[:2]


@pytest.mark.parametrize("lo, hi", [(0.0, 30.0), (30.0, 60.0), (60.0, 90.0)])
def test_yaw_bins_hold_their_range(lo, hi):
    trials = split_trials(SCENE, None, 12, 0, TrialConfig(min_yaw_change_deg=lo, max_yaw_change_deg=hi))
    assert all(lo - 1e-6 <= t.yaw_change_deg <= hi + 1e-6 for t in trials)


def test_table1_cells_bins_frictions_methods():
    cells = build_cells("table1", SuiteConfig(trials=30))
    assert len(cells) == 3 * 2 * 3
    labels = {(c.label_dict["friction"], c.label_dict["bin"], c.run.method) for c in cells}
    assert ("B", "60-90", "open_loop") in labels and ("A", "0-30", "dexmove") in labels
    # the same trials for every method of one (friction, bin)
    by_key: dict = {}
    for c in cells:
        by_key.setdefault((c.label_dict["friction"], c.label_dict["bin"]), set()).add(
            tuple(t.key + repr(t.target) for t in c.run.make_trials(SCENE)))
    assert all(len(v) == 1 for v in by_key.values())


def test_small_cells_rotate_their_objects_over_the_bins():
    assert [t.object for t in split_trials(SCENE, ["book", "mouse", "lego"], 2, 0, rotate=2)] == ["book", "lego"]
    cells = build_cells("table1", SuiteConfig(trials=3, methods=("single_contact_push",)))
    covered = {t.object for c in cells for t in c.run.make_trials(SCENE)}
    assert covered == set(SCENE.object_names)
    a_and_b = {c.label_dict["friction"]: [t.key for t in c.run.make_trials(SCENE)] for c in cells
               if c.label_dict["bin"] == "30-60"}
    assert a_and_b["A"] == a_and_b["B"] == ["book/0", "large can/0", "small can/0"]


def test_table2_bins_distances():
    cells = build_cells("table2", SuiteConfig(trials=6, methods=("single_contact_push",)))
    assert [c.label_dict["bin"] for c in cells] == ["5-15", "15-30", "30-45"]
    for c, (lo, hi) in zip(cells, [(0.05, 0.15), (0.15, 0.30), (0.30, 0.45)], strict=True):
        assert all(lo - 1e-9 <= t.distance_m <= hi + 1e-9 for t in c.run.make_trials(SCENE))


def test_identical_cells_share_one_run():
    cfg = SuiteConfig(trials=30)
    t3 = {c.label_dict["object"]: c.run.run_id for c in build_cells("table3", cfg) if c.run.method == "dexmove"}
    t4 = [c for c in build_cells("table4", cfg) if c.label_dict["sigma"] == 0.0]
    assert {c.run.run_id for c in t4} == {t3["book"], t3["large can"]}
    rob = build_cells("robustness", cfg)
    flat = [c for c in rob if c.label_dict["condition"] in ("flat", "aruco")]  # the headline's tracker
    uneven = [c for c in rob if c.label_dict["condition"] == "uneven"]
    assert all(c.run.run_id == t3[c.label_dict["object"]] for c in flat)
    assert all(c.run.run_id not in t3.values() for c in uneven)
    others = [c for c in rob if c.label_dict["condition"] in ("markerless", "exact")]
    assert others and all(c.run.run_id not in t3.values() for c in others)
    assert {c.run.eval_config().tracker_run for c in others} == {"markerless", "exact"}
    seen = {c.label_dict["condition"]: c for c in rob if c.label_dict["study"] == "perception"
            and c.label_dict["object"] == "book"}
    assert seen["camera"].run.run_id == t3["book"]  # the headline's perception: the same run as Table 3
    assert seen["model"].run.perception == "model" and seen["model"].run.run_id not in t3.values()
    assert all(c.run.perception == "camera" for c in build_cells("table1", cfg))
    model_suite = SuiteConfig(trials=30, perception="model")  # the other way round: camera cells beside
    assert {c.run.perception for c in build_cells("robustness", model_suite)} == {"model", "camera"}
    assert "perception" not in RunSpec("dexmove", ("book",), 1, perception="model").identity()  # old runs resume
    p = plan("all", cfg)
    assert p["tables"]["table4"]["new_trials"] == 300 - 2 * 30  # sigma 0 comes from Table 3
    assert p["trials"] == sum(t["new_trials"] for t in p["tables"].values())


def test_overrides_and_errors():
    cells = build_cells("table3", SuiteConfig(trials=1, methods=("single_contact_push",), objects=("book", "mouse")))
    assert [(c.run.method, c.label_dict["object"]) for c in cells] == [("single_contact_push", "book"),
                                                                       ("single_contact_push", "mouse")]
    with pytest.raises(ConfigError, match="unknown suite table 'table9'.*table1"):
        build_cells("table9", SuiteConfig())
    with pytest.raises(RegistryError, match="unknown evaluation method 'nope'"):
        _ = RunSpec("nope", ("book",), 1).run_id
    with pytest.raises(ConfigError, match="trials must be >= 1"):
        SuiteConfig(trials=0)


def test_shims_lie_under_parts_of_the_footprint():
    run = RunSpec("single_contact_push", ("book", "large can"), 4, surface="uneven", shims=ShimConfig())
    for trial in run.make_trials(SCENE):
        scene = trial_world_scene(run, trial)
        assert scene == trial_world_scene(run, trial)  # deterministic per trial
        obj, *shims = scene.objects
        assert obj.name == trial.object and obj.pose2d.distance_to(trial.start) < 1e-9
        assert 1 <= len(shims) <= 2
        fp = obj.footprint()
        for s in shims:
            assert 0.003 <= s.size[2] <= 0.008 and s.name.startswith("shim_")
            x, y = s.pose[:2]
            # shim centre inside the object's convex footprint (all cross products one sign)
            edges = np.roll(fp, -1, axis=0) - fp
            rel = np.array([x, y]) - fp
            assert np.all(edges[:, 0] * rel[:, 1] - edges[:, 1] * rel[:, 0] >= 0)
            assert polygon_area(s.footprint()) < polygon_area(fp)  # under a part of it
    flat = RunSpec("single_contact_push", ("book",), 1)
    assert trial_world_scene(flat, flat.make_trials(SCENE)[0]) is trial_world_scene(flat, flat.make_trials(SCENE)[0])


def test_shim_config_is_validated():
    with pytest.raises(ConfigError, match="height_m"):
        ShimConfig(height_m=(0.0, 0.01))
    with pytest.raises(ConfigError, match="count"):
        ShimConfig(count=(0, 1))
    fp = SCENE.object("book").footprint()
    shims = draw_shims(fp, math.radians(0.0), np.random.default_rng(1), ShimConfig(count=(2, 2), height_m=(0.005, 0.005)))
    assert len(shims) == 2 and all(s.size[2] == 0.005 for s in shims)

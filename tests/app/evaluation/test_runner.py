"""The runner: a real skill on fresh sim rigs, success from the true final pose, workers, resume, methods."""

from __future__ import annotations

import pytest

from dexmove_app.evaluation import (
    EvalConfig,
    SkillsBackend,
    get_method,
    register_method,
    run_eval,
    run_trial,
    trial_for,
)
from dexmove_app.evaluation import methods as methods_module
from dexmove_app.rig import load_scene_arg
from hardware.errors import ConfigError, RegistryError

FAST = {"timeout_s": 12.0}


def _cfg(**kw):
    base = {"objects": ("book",), "trials": 2, "seed": 0, "method_options": FAST, "perception": "model"}
    return EvalConfig(**{**base, **kw})


def test_run_trial_judges_the_true_final_pose():
    cfg = _cfg()
    scene = load_scene_arg("default")
    trial = trial_for(scene, "book", 0, 0)
    rec = run_trial(trial, cfg, SkillsBackend(), scene)
    assert rec["key"] == "book/0" and rec["method"] == "single_contact_push"
    assert rec["start"] == trial.to_dict()["start"] and rec["target"] == trial.to_dict()["target"]
    assert rec["control_steps"] > 30 and rec["sim_time_s"] > 1.0
    # success agrees with the skill's own verdict on this noiseless rig, and with the recorded errors
    assert rec["success"] == rec["skill_success"]
    if rec["success"]:
        assert rec["pos_err_m"] <= max(0.1 * trial.distance_m, 0.01) + 1e-9
    assert rec["self_collision"] is False


def test_short_time_out_fails_the_trial():
    cfg = _cfg(trials=1, method_options={"timeout_s": 1.0})
    report = run_eval(cfg, SkillsBackend())
    (rec,) = report["trials"]
    assert rec["success"] is False and "timed out" in rec["message"]
    assert report["success_rate"] == 0.0 and report["mean_time_s"] is None


def test_results_are_the_same_for_any_worker_count_and_resume(tmp_path):
    cfg = _cfg()
    out = tmp_path / "r.jsonl"
    one = run_eval(cfg, SkillsBackend(), workers=1, out=out)
    two = run_eval(cfg, SkillsBackend(), workers=2)

    def strip(report):
        return [{k: v for k, v in t.items() if k not in ("wall_s", "metrics")} for t in report["trials"]]

    assert strip(one) == strip(two)
    assert one["success_rate"] == two["success_rate"] and set(one["per_object"]) == {"book"}
    seen = []
    resumed = run_eval(cfg, SkillsBackend(), out=out, on_trial=seen.append)
    assert seen == [] and resumed["resumed_trials"] == 2 and strip(resumed) == strip(one)
    with pytest.raises(ConfigError, match="another evaluation.*seed"):
        run_eval(_cfg(seed=1), SkillsBackend(), out=out)


def test_method_registry():
    assert get_method("single_contact_push").skill == "single_contact_push"
    with pytest.raises(RegistryError, match="unknown evaluation method 'dexmvoe'.*single_contact_push"):
        get_method("dexmvoe")
    with pytest.raises(RegistryError, match="unknown evaluation method"):
        run_eval(EvalConfig(method="dexmvoe"), SkillsBackend())
    try:
        register_method("test_slow_push", "single_contact_push", "skills.single_contact_push", {"push_speed_m_s": 0.03})
        with pytest.raises(RegistryError, match="already registered"):
            register_method("test_slow_push", "single_contact_push", "skills.single_contact_push", {})
        assert get_method("test_slow_push").options == {"push_speed_m_s": 0.03}
    finally:
        methods_module._METHODS.pop("test_slow_push", None)


def test_config_errors():
    with pytest.raises(ConfigError, match="friction must be one of"):
        EvalConfig(friction="C")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="workers must be >= 1"):
        run_eval(_cfg(), SkillsBackend(), workers=0)


def test_bench_eval_reports_throughput():
    from dexmove_app.evaluation.bench import bench_eval

    res = bench_eval(SkillsBackend(), trials=1, workers=(1,), objects=("book",))
    (run,) = res["runs"]
    assert run["workers"] == 1 and run["trials"] == 1 and run["s_per_trial"] > 0 and run["sim_s_per_wall_s"] > 0


def test_a_trial_on_the_fr3_reports_the_arm_and_old_results_files_still_resume(tmp_path):
    from dexmove_app.evaluation.trials import IN_REACH_M, TrialConfig

    cfg = _cfg(arm="fr3", trials=1, trial=TrialConfig(reach_m=IN_REACH_M))
    scene = load_scene_arg("default")
    trial = trial_for(scene, "book", 0, 0, cfg.trial)
    rec = run_trial(trial, cfg, SkillsBackend(), scene)
    assert rec["arm"] == "fr3" and rec["arm_link_contacts"] == 0 and rec["arm_self_contacts"] == 0
    assert rec["arm_limit_hits"] >= 0 and 0 < rec["arm_peak_joint_speed_rad_s"]
    assert isinstance(rec["arm_reach_clamps"], int) and rec["control_steps"] > 30
    # options added after a results file was written do not appear at their defaults
    ident = _cfg().identity()
    assert "arm" not in ident and "reach_m" not in ident["trial"]
    assert cfg.identity()["arm"] == "fr3" and cfg.identity()["trial"]["reach_m"] == IN_REACH_M


def test_perception_is_part_of_a_results_file_identity():
    camera, model = EvalConfig(), EvalConfig(perception="model")
    assert camera.identity()["perception"] == "camera"
    assert "perception" not in model.identity()  # files written before the option (model clouds) still resume
    with pytest.raises(ConfigError, match=r"perception must be one of \['camera', 'model'\]"):
        EvalConfig(perception="oracle")  # type: ignore[arg-type]

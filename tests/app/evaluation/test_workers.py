"""Trials on Ray: ``run_jobs``'s orders and errors, and an evaluation, a suite run and rollouts on a local
Ray cluster whose results equal the local workers' for the same seed (wall-clock fields aside)."""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import pytest

from dexmove.data import EpisodeStore
from dexmove.ray_tasks import ray_address
from dexmove_app.evaluation import EvalConfig, SkillsBackend, run_eval
from dexmove_app.evaluation.rollouts import record_rollouts
from dexmove_app.evaluation.suite import SuiteConfig
from dexmove_app.evaluation.suite_tables import run_suite
from dexmove_app.evaluation.workers import run_jobs
from hardware.errors import ConfigError
from tests.app.evaluation.test_rollouts import CFG as ROLLOUTS
from tests.app.evaluation.test_rollouts import ScriptedBackend

REPO = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def ray_cluster():
    """A local two-CPU Ray whose workers can import this repository's tests (the scripted backend)."""
    ray = pytest.importorskip("ray", reason="ray is not installed (pip install 'dexmove[scale]')")
    path = os.pathsep.join(p for p in (str(REPO), os.environ.get("PYTHONPATH", "")) if p)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
             runtime_env={"env_vars": {"PYTHONPATH": path}})
    yield ray
    ray.shutdown()


def _slow_square(job: tuple[int, float]) -> int:
    value, delay_s = job
    time.sleep(delay_s)
    return value * value


def _refuse(job: int) -> int:
    raise ConfigError(f"job {job} refused")


def _divide_by_zero(job: int) -> float:
    return job / 0


def _wall_free(rec: dict) -> dict:
    """A trial record without its wall-clock durations (the record's and the skill's own)."""
    return {k: v for k, v in rec.items() if k != "wall_s"} | {
        "metrics": {k: v for k, v in rec["metrics"].items() if k != "wall_s"}}


def test_ray_address_reads_the_option() -> None:
    assert ray_address(None) is None and ray_address("local") is None
    assert ray_address("auto") == "auto" and ray_address(" 10.0.0.2:6379 ") == "10.0.0.2:6379"
    with pytest.raises(ConfigError, match="--ray needs 'auto'"):
        ray_address(" ")


def test_run_jobs_keeps_job_order_or_yields_as_finished(ray_cluster) -> None:
    jobs = [(v, 0.6 if v == 0 else 0.0) for v in range(5)]  # the first job finishes last
    assert list(run_jobs(_slow_square, jobs, ray="auto", ordered=True)) == [0, 1, 4, 9, 16]
    unordered = list(run_jobs(_slow_square, jobs, ray="auto"))
    assert sorted(unordered) == [0, 1, 4, 9, 16] and unordered[-1] == 0
    assert list(run_jobs(_slow_square, jobs[1:3], workers=1)) == [1, 4]  # in this process
    assert list(run_jobs(_slow_square, [], ray="auto")) == []


def test_an_error_in_a_ray_task_is_raised_as_it_was(ray_cluster) -> None:
    with pytest.raises(ConfigError) as err:
        list(run_jobs(_refuse, [1, 2], ray="auto", ordered=True))
    assert type(err.value) is ConfigError and str(err.value) == "job 1 refused"  # no remote traceback
    with pytest.raises(ZeroDivisionError):  # a bug keeps Ray's wrapper (and its traceback)
        list(run_jobs(_divide_by_zero, [1], ray="auto"))


def test_eval_on_ray_equals_local_workers(ray_cluster) -> None:
    cfg = EvalConfig(method="single_contact_push", objects=("book", "mouse"), trials=1, seed=0,
                     method_options={"timeout_s": 8.0})
    here = run_eval(cfg, SkillsBackend())
    on_ray = run_eval(cfg, SkillsBackend(), ray="auto")
    assert [t["key"] for t in on_ray["trials"]] == ["book/0", "mouse/0"]
    assert [_wall_free(t) for t in on_ray["trials"]] == [_wall_free(t) for t in here["trials"]]
    assert on_ray["success_rate"] == here["success_rate"] and on_ray["n"] == 2
    assert all(t["control_steps"] > 30 for t in on_ray["trials"])  # the trials did run


def test_suite_on_ray_equals_local_workers(ray_cluster) -> None:
    cfg = SuiteConfig(trials=1, methods=("single_contact_push",), objects=("book", "mouse"), timeout_s=8.0)
    here = run_suite("table3", cfg, SkillsBackend())
    on_ray = run_suite("table3", cfg, SkillsBackend(), ray="auto")
    assert on_ray["timing"]["ray"] == "auto" and on_ray["timing"]["trials_run_now"] == 2
    assert set(on_ray["runs"]) == set(here["runs"])
    for rid, run in on_ray["runs"].items():
        assert [_wall_free(t) for t in run["trials"]] == [_wall_free(t) for t in here["runs"][rid]["trials"]]


def test_rollouts_on_ray_store_what_local_workers_store(ray_cluster, tmp_path) -> None:
    here = record_rollouts(tmp_path / "here", ROLLOUTS, ScriptedBackend(), max_trials=2)
    on_ray = record_rollouts(tmp_path / "ray", ROLLOUTS, ScriptedBackend(), max_trials=2, ray="auto")
    assert on_ray == here and here["episodes"] >= 1
    a, b = EpisodeStore.open(tmp_path / "here"), EpisodeStore.open(tmp_path / "ray")
    assert a.metas == b.metas
    np.testing.assert_array_equal(a.episode_ends, b.episode_ends)
    for i in range(a.num_episodes):
        for name, value in a.episode(i).items():
            np.testing.assert_array_equal(b.episode(i)[name], value, err_msg=f"episode {i} {name}")

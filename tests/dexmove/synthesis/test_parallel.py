"""The same seed gives the same dataset serially, with 2 local worker processes and on Ray."""

from __future__ import annotations

import pytest

from dexmove.synthesis import iter_units, synthesize
from hardware.errors import ConfigError, RegistryError

from .conftest import TINY, assert_same_store

EPISODES = 4


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    path = tmp_path_factory.mktemp("serial") / "ds"
    synthesize(path, TINY, episodes=EPISODES, seed=0)
    return path


def test_two_local_workers_give_the_serial_dataset(serial, tmp_path):
    synthesize(tmp_path / "local", TINY, episodes=EPISODES, seed=0, backend="local", workers=2)
    assert_same_store(serial, tmp_path / "local")


def test_a_one_cpu_local_ray_cluster_gives_the_serial_dataset(serial, tmp_path):
    """Ray 2.61 has no local_mode any more: a single-node cluster with num_cpus=1 started for the run."""
    pytest.importorskip("ray")
    synthesize(tmp_path / "ray", TINY, episodes=EPISODES, seed=0, backend="ray", workers=1)
    assert_same_store(serial, tmp_path / "ray")


def test_unknown_backend_and_bad_workers():
    with pytest.raises(RegistryError, match="known"):
        iter_units(0, TINY, set(), backend="slurm")
    with pytest.raises(ConfigError, match="workers"):
        iter_units(0, TINY, set(), backend="local", workers=0)

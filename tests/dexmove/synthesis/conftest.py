"""Shared helpers: a tiny synthesis config and a store comparison."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dexmove.data.schema import ALL_ARRAYS
from dexmove.data.store import EpisodeStore
from dexmove.synthesis import preset

TINY = preset("tiny").with_overrides(keep_rejected=True)
"""Few candidates, short tests and targets; failed replays kept so that every unit with a contact
yields episodes (the tests need episodes, not successes)."""


@pytest.fixture
def tiny():
    return TINY


def store_content(path: Path) -> tuple[dict[str, np.ndarray], list[dict], list[dict]]:
    """Every array, the episode metadata and the unit records without wall-clock timings."""
    st = EpisodeStore.open(path)
    arrays = {}
    for name, spec in ALL_ARRAYS.items():
        arrays[name] = st.step_slice(name, 0, st.num_frames) if spec.per == "step" else st.episode_array(name)
    units = [{k: v for k, v in u.items() if k != "seconds"} for u in st.units]
    return arrays, st.metas, units


def assert_same_store(a: Path, b: Path) -> None:
    arr_a, meta_a, units_a = store_content(a)
    arr_b, meta_b, units_b = store_content(b)
    assert meta_a == meta_b
    assert units_a == units_b
    for name in arr_a:
        np.testing.assert_array_equal(arr_a[name], arr_b[name], err_msg=name)

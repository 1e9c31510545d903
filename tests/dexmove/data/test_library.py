"""`dexmove data library`: successful episodes of a store -> the open-loop trajectory library."""

from __future__ import annotations

import numpy as np
from typer.testing import CliRunner

from dexmove.data import EpisodeStore
from dexmove.data.library import TrajectoryLibrary, to_frame
from dexmove_app.cli.main import app

from .test_store import make_episode


def test_library_keeps_successful_episodes_in_their_start_frame(tmp_path):
    store = EpisodeStore.create(tmp_path / "ds")
    eps = []
    for i in range(6):
        ep = make_episode(i, frames=10 + i)
        ep.arrays["success"] = np.bool_(i % 2 == 0)
        ep.meta["object"] = {"name": f"obj{i}"}
        store.append(ep)
        eps.append(ep)
    store.close()
    result = CliRunner().invoke(app, ["data", "library", str(tmp_path / "ds"), "--out", str(tmp_path / "lib"),
                                      "--max-frames", "20", "--json"])
    assert result.exit_code == 0, result.output
    lib = TrajectoryLibrary.load(tmp_path / "lib")
    assert lib.objects == ["obj0", "obj2", "obj4"]
    np.testing.assert_array_equal(lib.length, [10, 12, 14])
    a = eps[2].arrays
    plan = np.concatenate([a["a_hand_plan"], a["wrist_rot6d_plan"], a["wrist_pos_plan"]], axis=1)
    want = to_frame(plan, a["obj_init"][:2].astype(float), float(a["obj_init"][2]))
    np.testing.assert_allclose(lib.plan[1, :12], want, atol=1e-5)
    np.testing.assert_allclose(lib.plan[1, 12:], np.repeat(want[-1:], 8, axis=0), atol=1e-5)  # padded


def test_library_of_a_store_without_successes_is_refused(tmp_path):
    store = EpisodeStore.create(tmp_path / "ds")
    ep = make_episode(0)
    ep.arrays["success"] = np.bool_(False)
    store.append(ep)
    store.close()
    result = CliRunner().invoke(app, ["data", "library", str(tmp_path / "ds"), "--out", str(tmp_path / "lib")])
    assert result.exit_code == 2 and "no successful episodes" in result.output

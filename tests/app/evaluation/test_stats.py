"""Wilson intervals and the aggregate report."""

from __future__ import annotations

import pytest

from dexmove_app.evaluation import summarize, wilson_interval


def test_wilson_interval_known_values():
    lo, hi = wilson_interval(8, 10)
    assert lo == pytest.approx(0.4902, abs=1e-4) and hi == pytest.approx(0.9433, abs=1e-4)
    lo, hi = wilson_interval(0, 30)
    assert lo == 0.0 and hi == pytest.approx(0.1135, abs=1e-4)
    lo, hi = wilson_interval(30, 30)
    assert hi == 1.0 and lo == pytest.approx(0.8865, abs=1e-4)
    assert wilson_interval(0, 0) == (0.0, 1.0)
    with pytest.raises(ValueError, match="0 <= successes <= n"):
        wilson_interval(4, 3)


def test_summarize_per_object_and_mean_time_of_successes():
    trials = [
        {"object": "book", "success": True, "time_s": 4.0},
        {"object": "book", "success": False, "time_s": 45.0},
        {"object": "mouse", "success": True, "time_s": 8.0},
        {"object": "mouse", "success": True, "time_s": 12.0},
    ]
    s = summarize(trials)
    assert s["success_rate"] == 0.75 and s["n"] == 4 and s["successes"] == 3
    assert s["mean_time_s"] == pytest.approx(8.0)  # failures do not count towards the time
    assert list(s["per_object"]) == ["book", "mouse"]
    assert s["per_object"]["book"]["success_rate"] == 0.5
    assert s["per_object"]["book"]["mean_time_s"] == 4.0
    assert s["per_object"]["mouse"]["success_ci95"][1] == 1.0
    none = summarize([{"object": "can", "success": False, "time_s": 45.0}])
    assert none["mean_time_s"] is None and none["success_rate"] == 0.0

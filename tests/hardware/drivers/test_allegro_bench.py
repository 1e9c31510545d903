"""``dexmove bench allegro`` states its verdict against each of its goals."""

from hardware.drivers.allegro_bench import GOALS, judge


def _res(rate_hz=333.0, dropped=0, p95_ms=1.0):
    return {"state_rate_hz": rate_hz, "dropped_cycles": dropped, "reaction_ms_p95": p95_ms}


def test_every_goal_is_judged_on_what_was_measured():
    ok = judge(_res())
    assert set(ok) == set(GOALS) and all(g["ok"] for g in ok.values())
    assert ok["state_rate"]["value"] == 333.0 and "333 Hz" in ok["state_rate"]["goal"]
    slow = judge(_res(rate_hz=250.0, dropped=2, p95_ms=3.5))
    assert not any(g["ok"] for g in slow.values())
    assert judge(_res(rate_hz=0.96 * 333))["state_rate"]["ok"]  # within the timer's jitter
    assert not judge(_res(p95_ms=float("nan")))["reaction_p95"]["ok"]  # no measurement is no pass


def test_the_command_prints_a_verdict_per_goal(capsys):
    from dexmove_app.cli.main import main

    assert main(["bench", "allegro", "--seconds", "1.2"]) == 0
    out = " ".join(capsys.readouterr().out.split())
    for goal in GOALS.values():
        assert f"PASS {goal}" in out or f"FAIL {goal}" in out
    assert "every goal met" in out or "some goals were not met" in out

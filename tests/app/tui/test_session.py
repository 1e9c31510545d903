"""The TUI session without a terminal: parse, run with telemetry, stop from another thread, hardware rules."""

from __future__ import annotations

import threading

import pytest

from dexmove_app.tui import SessionConfig, Telemetry
from hardware.errors import ConfigError, SafetyError
from tasks import ClarificationError, TaskEvent


def test_parse_then_run_reports_events_and_telemetry(make_session):
    s = make_session()
    assert s.mode == "sim" and s.confirm_required and s.skill_name == "single_contact_push"
    goals = s.parse("move the large can 10 cm forward")
    assert [g.object for g in goals.goals] == ["large can"]
    seen: list = []
    report = s.run_goals(goals, seen.append)
    assert report.success and report.status == "succeeded"
    kinds = [e.kind for e in seen if isinstance(e, TaskEvent)]
    assert kinds[0] == "plan" and "step_start" in kinds and kinds[-1] == "done"
    tele = [e for e in seen if isinstance(e, Telemetry)]
    assert len(tele) >= 2  # live snapshots during the run, and a last one after it
    assert {"perceive", "contact", "push"} & {t.phase for t in tele}
    x0 = s.scene.object("large can").pose2d.x
    assert tele[-1].snapshot.poses["large can"].x == pytest.approx(x0 + 0.10, abs=0.015)
    assert not s.running


def test_clarification_before_anything_moves(make_session):
    s = make_session()
    before = s.snapshot().poses
    with pytest.raises(ClarificationError) as err:
        s.parse("move the can to region 1")
    assert set(err.value.candidates) == {"large can", "small can"}
    assert s.snapshot().poses == before


def test_stop_from_another_thread_cancels_and_the_next_command_runs(make_session):
    s = make_session()
    stopped_at: list[float] = []

    def on_event(e):
        if isinstance(e, TaskEvent) and e.kind == "skill" and e.skill_event.kind == "phase" and not stopped_at:
            if e.skill_event.data.get("phase") == "contact":  # stop from a UI-like thread, mid-approach
                t = threading.Thread(target=lambda: stopped_at.append(s.rig.clock.now()) or s.stop("test stop"))
                t.start()
                t.join()

    report = s.run_goals(s.parse("move the book 8 cm back"), on_event)
    assert report.status == "cancelled" and not report.success and "test stop" in report.message
    assert s.rig.arm.stopped and s.rig.hand.stopped and s.stopped_reason == "test stop"
    assert s.rig.clock.now() - stopped_at[0] < 0.1  # halted within a few control steps of simulated time
    report = s.run_goals(s.parse("move the book 4 cm back"))  # sim: the next command clears the stop
    assert report.success and not s.rig.arm.stopped and s.stopped_reason == ""


def test_hardware_mode_always_confirms_and_needs_clear_after_a_stop(make_session):
    s = make_session(confirm_in_sim=False)
    assert not s.confirm_required
    s.rig.mode = "hardware"  # the rules follow the rig's mode
    assert s.confirm_required
    s.stop("operator")
    with pytest.raises(SafetyError, match="':clear'"):
        s.run_goals(s.parse("move the book 4 cm back"))
    s.clear_stop()
    s.rig.mode = "sim"
    assert s.run_goals(s.parse("move the book 4 cm back")).success


def test_layout_loading_and_tidy(make_session, tmp_path):
    s = make_session()
    with pytest.raises(ConfigError, match="no layout loaded"):
        s.tidy()
    lay = tmp_path / "two.yaml"
    lay.write_text("scene: default\ntargets:\n  large can: [0.29, -0.20, 0]\n  book: [-0.19, -0.22, 0]\n")
    layout = s.load_layout(lay)
    assert {g.object for g in layout.goals()} == {"large can", "book"}
    report = s.tidy()
    assert report.success and {r.object for r in report.results} == {"large can", "book"}
    other = tmp_path / "ws.yaml"
    other.write_text("scene: workshop\ntargets:\n  mug: [0.0, 0.0, 0]\n")
    with pytest.raises(ConfigError, match="start the TUI with --scene"):
        s.load_layout(other)
    assert s.layout is layout  # the loaded layout is kept


def test_config_is_validated():
    with pytest.raises(ConfigError, match="--speed"):
        SessionConfig(sim_speed=-1)
    with pytest.raises(ConfigError, match="--max-attempts"):
        SessionConfig(max_attempts=0)


def test_stop_key_also_trips_the_safety_monitor():
    """Behind the safety layer (as on hardware) the stop also latches the monitor's emergency stop."""
    from dexmove_app.tui import TuiSession
    from hardware.safety import make_safe_rig
    from hardware.sim import SimRigSettings, build_sim_rig

    _, raw = build_sim_rig(SimRigSettings(perception="model"))
    safe = make_safe_rig(raw)
    safe.scene = raw.scene
    s = TuiSession(SessionConfig(skill="single_contact_push", sim_speed=0.0), rig=safe)
    try:
        assert s.run_goals(s.parse("move the large can 5 cm forward")).success  # runs through the safety layer
        s.stop("stop key (Esc)")
        kinds = [(e.kind, e.message) for e in safe.monitor.events]
        assert ("estop", "stop key (Esc)") in kinds
        assert safe.arm.stopped and safe.hand.stopped
        assert s.run_goals(s.parse("move the large can 3 cm back")).success  # cleared (sim rules) and moving again
    finally:
        s.close()

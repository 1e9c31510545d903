"""The Textual app through its ``run_test`` pilot: command -> goals -> confirm -> run -> map; stop; clarification."""

from __future__ import annotations

import asyncio
import time

import numpy as np
from textual.widgets import DataTable, RichLog, Static

from dexmove_app.tui import DexMoveApp, Telemetry
from dexmove_app.tui.messages import TelemetryMessage
from dexmove_app.tui.widgets import ConfirmScreen, MapView

SIZE = (140, 44)


async def _until(pilot, cond, timeout_s: float = 20.0) -> None:
    t0 = time.perf_counter()
    while not cond():
        if time.perf_counter() - t0 > timeout_s:
            raise AssertionError("timed out waiting for the app")
        await pilot.pause(0.02)


def _log(app) -> str:
    return "\n".join(line.text for line in app.query_one("#log", RichLog).lines)


async def _type(pilot, text: str) -> None:
    """Put ``text`` on the command line and press Enter (typing key by key is tested once, it is slow)."""
    await pilot.click("#command")
    pilot.app.query_one("#command").value = text
    await pilot.press("enter")


def _object_centre(view: MapView, name: str) -> np.ndarray:
    """Table (x, y) of the cells drawn in ``name``'s colour on the map as it is shown now."""
    from dexmove_app.tui.map_view import _hex, render_map

    obj = view.scene.object(name)
    grid = render_map(view.scene, view.poses, view.content_size.width, view.content_size.height)
    colour = _hex(obj.rgba())
    cells = [(r, c) for r in range(grid.rows) for c in range(grid.cols) if grid.styles[r][c].bgcolor.name == colour]
    return np.mean([grid.centres()[r, c] for r, c in cells], axis=0)


def test_command_goals_confirm_run_and_the_map_moves(make_session):
    session = make_session()

    async def scenario():
        app = DexMoveApp(session=session)
        async with app.run_test(size=SIZE) as pilot:
            await _until(pilot, lambda: app.state == "idle")
            status = str(app.query_one("#status", Static).render())
            assert "SIM" in status and "model clouds (privileged)" in status  # privileged perception is flagged
            view = app.query_one("#map", MapView)
            before = _object_centre(view, "large can")
            await _type(pilot, "move the large can 10 cm forward")
            await _until(pilot, lambda: isinstance(app.screen, ConfirmScreen))
            # the goals are shown before anything moves, and the target is outlined on the map
            assert "large can" in str(app.screen.query_one("#confirm-goals", Static).render())
            assert set(view.targets) == {"large can"} and app.session.snapshot().poses == view.poses
            # live updates reach the main screen's panels while the dialog is open
            app.post_message(TelemetryMessage(Telemetry(session.snapshot())))
            await pilot.pause(0.1)
            assert isinstance(app.screen, ConfirmScreen) and app.is_running
            await pilot.press("y")
            await _until(pilot, lambda: app.report is not None)
            await pilot.pause(0.1)
            assert app.report.status == "succeeded"
            assert "succeeded" in _log(app)
            table = app.query_one("#results", DataTable)
            assert table.row_count == 1 and "ok" in str(table.get_row_at(0)[3])
            after = _object_centre(view, "large can")
            assert after[0] - before[0] > 0.06 and abs(after[1] - before[1]) < 0.03  # 10 cm forward on the map
            assert app.state == "idle"

    asyncio.run(scenario())


def test_stop_key_halts_a_running_task(make_session):
    session = make_session(sim_speed=1.0, confirm_in_sim=False)  # real time, so there is time to press Esc

    async def scenario():
        app = DexMoveApp(session=session)
        async with app.run_test(size=SIZE) as pilot:
            await _until(pilot, lambda: app.state == "idle")
            await _type(pilot, "move the book 8 cm back")
            await _until(pilot, lambda: app._move is not None and session.rig.clock.now() > 0.5)
            assert session.running
            await pilot.press("escape")
            wrist_at_stop = session.rig.arm.read_state().wrist_pose.position.copy()
            book_at_stop = session.snapshot().poses["book"]
            await _until(pilot, lambda: app.report is not None, 10.0)
            assert app.report.status == "cancelled" and "stop key" in app.report.message
            # motion halted at once: the wrist holds (within the weld's give) and the book stays put
            wrist_after = session.rig.arm.read_state().wrist_pose.position
            assert np.linalg.norm(wrist_after - wrist_at_stop) < 0.01
            assert session.snapshot().poses["book"].distance_to(book_at_stop) < 0.005
            assert session.rig.arm.stopped and not session.running
            assert "STOP" in _log(app) and app.state == "stopped"
            step = str(app.query_one("#step", Static).render())
            assert "cancelled" in step and "holding" in step
            session.config.__dict__["sim_speed"] = 0.0  # the next command clears the stop and runs
            await _type(pilot, "move the book 4 cm back")
            await _until(pilot, lambda: app.report is not None and app.report.status == "succeeded")
            assert "succeeded" in str(app.query_one("#step", Static).render())
            await _type(pilot, "move the can to region 1")  # a new command clears the old outcome
            await _until(pilot, lambda: "question:" in _log(app))
            assert app.report is None and "succeeded" not in str(app.query_one("#step", Static).render())

    asyncio.run(scenario())


def test_bad_command_shows_the_clarification_and_the_app_goes_on(make_session):
    session = make_session()

    async def scenario():
        app = DexMoveApp(session=session)
        async with app.run_test(size=SIZE) as pilot:
            await _until(pilot, lambda: app.state == "idle")
            assert app.focused is app.query_one("#command")  # typing goes to the command line from the start
            await _type(pilot, "move the can to region 1")
            await _until(pilot, lambda: "question:" in _log(app))  # asked, never guessed
            assert "'large can' or 'small can'" in _log(app)
            assert "which can" in str(app.query_one("#task", Static).render())
            assert not isinstance(app.screen, ConfirmScreen) and app.state == "idle"
            before = session.snapshot().poses
            await _type(pilot, "move the book 4 cm back")  # parsed and shown, then declined: nothing moves
            await _until(pilot, lambda: isinstance(app.screen, ConfirmScreen))
            await pilot.press("n")
            await _until(pilot, lambda: "not run" in _log(app))
            assert session.snapshot().poses == before and app.report is None and app.state == "idle"
            await _type(pilot, ":bogus")
            assert "unknown command" in _log(app)
            # history and completion on the command line
            box = app.query_one("#command")
            await pilot.press("up")
            assert box.value == ":bogus"
            await pilot.press("up", "up")
            assert box.value == "move the can to region 1"
            box.value = ""
            await pilot.press(*"move the sma", "tab")
            assert box.value == "move the small can"

    asyncio.run(scenario())


def test_layout_and_tidy_from_the_ui(make_session, tmp_path):
    session = make_session(confirm_in_sim=False)
    lay = tmp_path / "one.yaml"
    lay.write_text("scene: default\ntargets:\n  large can: [0.29, -0.20, 0]\n")

    async def scenario():
        app = DexMoveApp(session=session)
        async with app.run_test(size=SIZE) as pilot:
            await _until(pilot, lambda: app.state == "idle")
            await _type(pilot, f":layout {tmp_path / 'missing.yaml'}")
            assert "LayoutError" in _log(app) or "not found" in _log(app).lower() or "no such" in _log(app).lower()
            await _type(pilot, f":layout {lay}")
            assert set(app.query_one("#map", MapView).targets) == {"large can"}
            await pilot.press("ctrl+t")
            await _until(pilot, lambda: app.report is not None)
            assert app.report.status == "succeeded" and app.report.final["large can"]["reached"]

    asyncio.run(scenario())


def test_a_skills_own_waypoint_is_drawn_on_the_map(make_session):
    from dexmove_app.tui.messages import TaskEventMessage
    from hardware.geometry import Pose2D
    from skills.base import SkillEvent
    from skills.move_goal import MoveGoal
    from tasks.executor import TaskEvent

    session = make_session()

    async def scenario():
        app = DexMoveApp(session=session)
        async with app.run_test(size=SIZE) as pilot:
            await _until(pilot, lambda: app.state == "idle")
            view = app.query_one("#map", MapView)
            start = {"object": "book", "move_kind": "place", "attempt": 1,
                     "goal": MoveGoal.from_degrees("book", -0.1, -0.2, 60.0)}
            app.post_message(TaskEventMessage(TaskEvent("step_start", 0.0, start, step=0)))
            swing = SkillEvent("move_object_to_pose", "info", 0.1,
                               {"waypoint": [0.0, -0.05, 0.5], "message": "turning by way of (0.000, -0.050) m, 29 deg"})
            app.post_message(TaskEventMessage(TaskEvent("skill", 0.1, step=0, skill_event=swing)))
            await _until(pilot, lambda: view.waypoint is not None)
            assert view.waypoint == ("book", Pose2D(0.0, -0.05, 0.5))
            assert "book" in view.targets  # the goal's outline stays
            assert "turning by way of" in _log(app)

    asyncio.run(scenario())

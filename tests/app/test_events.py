"""The lines `dexmove run`, `tidy` and the TUI's log print for a step's result."""

from __future__ import annotations

from dexmove_app.events import event_lines
from hardware.geometry import Pose2D
from tasks.executor import TaskEvent
from tasks.report import StepResult


def _done(result: StepResult) -> TaskEvent:
    return TaskEvent("step_done", 1.0, {"result": result.to_dict()}, step=0)


def test_a_step_the_skill_left_alone_for_want_of_room_reads_as_no_room_not_failed():
    crowded = StepResult("blue block", "place", Pose2D(0.1, 0.0, 0.0), False, 0.11, 0.2, 0.0, 1, "failed",
                         "blue block: left where it is: no contact leaves the hand room beside blue can",
                         "move_object_to_pose", crowded=True, crowded_by=("blue can",))
    assert crowded.to_dict()["crowded_by"] == ["blue can"]
    (line,) = event_lines(_done(crowded))
    assert line.text.startswith("  no room blue block: ") and "blue can" in line.text and line.style == "yellow"
    failed = StepResult("blue block", "place", Pose2D(0.1, 0.0, 0.0), False, 0.02, 4.0, 19.2, 1, "failed",
                        "missed target", "move_object_to_pose")
    assert "crowded_by" not in failed.to_dict()
    (line,) = event_lines(_done(failed))
    assert line.text.startswith("  failed blue block: 2.0 cm, 4.0 deg, 19.2 s") and line.style == "red"


def test_the_tui_results_table_marks_a_step_left_alone_for_want_of_room():
    import asyncio

    from textual.app import App
    from textual.widgets import DataTable

    from dexmove_app.tui.widgets import ExecutionPanel

    crowded = StepResult("blue block", "place", Pose2D(0.1, 0.0, 0.0), False, 0.11, 0.2, 0.0, 1, "failed",
                         "left where it is", "move_object_to_pose", crowded=True, crowded_by=("blue can",))
    failed = StepResult("blue block", "place", Pose2D(0.1, 0.0, 0.0), False, 0.02, 4.0, 19.2, 2, "failed",
                        "missed target", "single_contact_push")

    class One(App):
        def compose(self):
            yield ExecutionPanel(id="execution")

    async def scenario():
        app = One()
        async with app.run_test() as pilot:
            panel = app.query_one(ExecutionPanel)
            panel.add_result(0, crowded.to_dict())
            panel.add_result(1, failed.to_dict())
            await pilot.pause()
            table = app.query_one("#results", DataTable)
            return [str(table.get_row_at(i)[3]) for i in range(table.row_count)]

    assert asyncio.run(scenario()) == ["no room", "failed"]

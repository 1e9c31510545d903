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

"""Messages the worker threads post to the app (``App.post_message`` is thread-safe)."""

from __future__ import annotations

from typing import Any

from textual.message import Message

__all__ = ["CommandFailed", "GoalsParsed", "SessionFailed", "SessionReady", "TaskEventMessage", "TaskFinished",
           "TelemetryMessage"]


class SessionReady(Message):
    """The rig is built and connected."""

    def __init__(self, session: Any):
        super().__init__()
        self.session = session


class SessionFailed(Message):
    """Building the rig failed (bad scene, hardware config...)."""

    def __init__(self, error: BaseException):
        super().__init__()
        self.error = error


class GoalsParsed(Message):
    """A command was parsed into goals (nothing moved yet)."""

    def __init__(self, text: str, goals: Any):
        super().__init__()
        self.text = text
        self.goals = goals


class CommandFailed(Message):
    """Parsing, loading or running a command raised an expected error (clarification, bad layout, safety)."""

    def __init__(self, text: str, error: BaseException):
        super().__init__()
        self.text = text
        self.error = error


class TaskEventMessage(Message):
    """A :class:`tasks.TaskEvent` from the running task."""

    def __init__(self, event: Any):
        super().__init__()
        self.event = event


class TelemetryMessage(Message):
    """A :class:`~dexmove_app.tui.session.Telemetry` snapshot (poses, hand, touches)."""

    def __init__(self, telemetry: Any):
        super().__init__()
        self.telemetry = telemetry


class TaskFinished(Message):
    """The task ended (succeeded, failed or cancelled) with its :class:`tasks.TaskReport`."""

    def __init__(self, report: Any):
        super().__init__()
        self.report = report

"""A rig: one device per role, opened and closed together.

Built from a config (simulated or real) by the application layer (``dexmove_app.rig``); skills and
tasks receive a :class:`Rig` and see only the interfaces.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal, Self

from .interfaces import Arm, Clock, DepthCamera, Device, Hand, ObjectTracker, TactileSensor

if TYPE_CHECKING:
    from .scene import Scene


@dataclass
class Rig:
    arm: Arm
    hand: Hand
    tactile: TactileSensor
    tracker: ObjectTracker
    clock: Clock
    cameras: dict[str, DepthCamera] = field(default_factory=dict)
    mode: Literal["sim", "hardware"] = "sim"
    scene: Scene | None = None
    """The table, objects, regions and people this rig works on (the scene file); skills use it to
    check goals (on the table, known object) before anything moves."""

    @property
    def devices(self) -> list[Device]:
        return [self.arm, self.hand, self.tactile, self.tracker, *self.cameras.values()]

    def connect(self) -> None:
        opened: list[Device] = []
        try:
            for d in self.devices:
                d.connect()
                opened.append(d)
        except BaseException:
            for d in reversed(opened):
                d.close()
            raise

    def close(self) -> None:
        """Close every device (actuators stop first); errors are raised after all were tried."""
        errors: list[BaseException] = []
        for d in [self.arm, self.hand, *[x for x in self.devices if x not in (self.arm, self.hand)]]:
            try:
                d.close()
            except Exception as e:  # noqa: BLE001 - keep closing the others
                errors.append(e)
        if errors:
            raise errors[0]

    def stop(self, reason: str = "stop requested") -> None:
        """The stop path: halt arm and hand at once (latched until ``clear_stop``)."""
        self.arm.stop(reason)
        self.hand.stop(reason)

    def clear_stop(self) -> None:
        self.arm.clear_stop()
        self.hand.clear_stop()

    def __enter__(self) -> Self:
        self.connect()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

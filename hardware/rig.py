"""A rig: one device per role, opened and closed together.

Built from a config (simulated or real) by the application layer (``dexmove_app.rig``); skills and
tasks receive a :class:`Rig` and see only the interfaces.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal, Self, get_args

from .errors import ConfigError, check_choice
from .interfaces import Arm, Clock, DepthCamera, Device, Hand, ObjectTracker, TactileSensor

if TYPE_CHECKING:
    from .scene import Scene

Perception = Literal["camera", "model"]
"""Where a skill's object point cloud comes from: ``camera`` - the depth cameras, masks and multi-view
fusion (always on hardware, the default in simulation); ``model`` - points on the scene model of the object
placed at its tracked pose, an exact, never-occluded shape (a privileged simulation-only option, reported
as such wherever a figure is made)."""

SensorModel = Literal["realistic", "ideal"]
"""A simulated rig's depth cameras: ``realistic`` - RealSense-like depth noise, missing pixels, quantisation
and mask errors (:mod:`hardware.sim.camera_noise`); ``ideal`` - the renderer's exact depth and segmentation."""

PERCEPTIONS: tuple[Perception, ...] = get_args(Perception)
SENSOR_MODELS: tuple[SensorModel, ...] = get_args(SensorModel)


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
    perception: Perception = "camera"
    """See :data:`Perception`; ``model`` needs the scene (and is refused on hardware)."""

    def __post_init__(self) -> None:
        check_choice(self.perception, PERCEPTIONS, "Rig.perception")
        if self.perception == "model" and (self.mode != "sim" or self.scene is None):
            raise ConfigError("Rig.perception 'model' (object clouds from the scene model) exists only on a "
                              f"simulated rig with a scene; this rig is {self.mode!r}"
                              + ("" if self.scene is not None else " without a scene"))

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

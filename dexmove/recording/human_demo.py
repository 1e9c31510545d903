"""Human demonstrations with the wearable tactile device (paper Sec. 3.2, Fig. 3) on real hardware.

The demonstrator wears the four tactile fingertips (:class:`~hardware.drivers.tactile_usb.USBTactileSensor`)
and pushes an object, tracked by the rig's object tracker, towards a target pose; the recorder stores the
four tactile streams, the object pose and the target at 30 FPS as a ``human_demo`` episode.
"""

from __future__ import annotations

from hardware.control import CONTROL_PERIOD_S
from hardware.errors import ConfigError
from hardware.geometry import Pose2D
from hardware.interfaces import Clock, ObjectTracker, TactileSensor

from ..data import EpisodeStore
from .recorder import DemoRecorder


def record_human_demo(store: EpisodeStore, tactile: TactileSensor, tracker: ObjectTracker, clock: Clock,
                      object_name: str, target: Pose2D, seconds: float, unit_id: int | None = None,
                      reset_reference: bool = True) -> int:
    """Record ``seconds`` of a demonstration at 30 FPS (the sensors connected; with ``reset_reference``
    the fingertips must be unloaded at the start, their state becomes the tactile zero). Returns the
    stored episode's index."""
    if not 0 < seconds <= 600:
        raise ConfigError(f"record demo: --seconds must be in (0, 600], got {seconds}")
    unit = unit_id if unit_id is not None else max(store.done_units(), default=-1) + 1
    rec = DemoRecorder(store, "human_demo", tactile, tracker)
    if reset_reference:
        tactile.reset_reference()
    rec.start(object_name)
    t_next = clock.now()
    for _ in range(max(1, int(round(seconds / CONTROL_PERIOD_S)))):
        clock.sleep_until(t_next)
        rec.capture()
        t_next += CONTROL_PERIOD_S
    end = tracker.read()[object_name].pose2d
    err = (float(end.distance_to(target)), abs(float(end.yaw_error_to(target))))
    index = rec.finish(target, unit, err, success=True, meta={"source": "wearable device"})
    store.flush()
    return index

"""Abstract hardware interfaces. Skills and tasks depend on these only, never on a concrete driver."""

from .arm import Arm, ArmLimits, WorkspaceBounds
from .base import Actuator, Clock, Device, Sensor
from .camera import DepthCamera
from .hand import Hand
from .tactile import TactileSensor
from .tracker import ObjectTracker

__all__ = [
    "Actuator",
    "Arm",
    "ArmLimits",
    "Clock",
    "DepthCamera",
    "Device",
    "Hand",
    "ObjectTracker",
    "Sensor",
    "TactileSensor",
    "WorkspaceBounds",
]

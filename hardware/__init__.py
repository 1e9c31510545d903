"""DexMove hardware layer: interfaces, shared data types, drivers and the MuJoCo simulator.

Nothing here imports from ``dexmove_app``, ``skills`` or ``tasks``.
"""

from .errors import ConfigError, DeviceError, DexMoveError, SafetyError, SceneError, StaleSensorError
from .geometry import Pose2D, Pose3D

__all__ = ["ConfigError", "DeviceError", "DexMoveError", "Pose2D", "Pose3D", "SafetyError", "SceneError",
           "StaleSensorError"]

"""The MuJoCo tabletop world with the tactile Allegro hand, and simulated devices (dry-run mode).

Importing this package picks a headless rendering backend (``MUJOCO_GL=egl``) unless one is set.
"""

from .render import ensure_backend

ensure_backend()

from ..models.allegro_hand import HandModelConfig  # noqa: E402
from .camera_noise import CameraNoiseConfig  # noqa: E402
from .config import CameraSpec, WorldConfig, default_cameras  # noqa: E402
from .devices import (  # noqa: E402
    SimArm,
    SimClock,
    SimDepthCamera,
    SimHand,
    SimObjectTracker,
    SimSensorsConfig,
    SimTactileSensor,
    TrackerNoiseConfig,
)
from .factory import (  # noqa: E402
    SensorModel,
    SimRigSettings,
    build_sim,
    build_sim_rig,
    make_sim_rig,
    sim_cameras,
    tracker_model_for,
)
from .markerless_model import MarkerlessModelConfig  # noqa: E402
from .tactile_model import SimTactileModel, TactileModelConfig  # noqa: E402
from .tracker_model import TRACKER_MODELS, ArucoModelConfig, TrackerModel  # noqa: E402
from .view import ViewCamera  # noqa: E402
from .world import ContactInfo, SimWorld  # noqa: E402

__all__ = [
    "TRACKER_MODELS",
    "ArucoModelConfig",
    "CameraNoiseConfig",
    "CameraSpec",
    "ContactInfo",
    "HandModelConfig",
    "MarkerlessModelConfig",
    "SensorModel",
    "SimArm",
    "SimClock",
    "SimDepthCamera",
    "SimHand",
    "SimObjectTracker",
    "SimRigSettings",
    "SimSensorsConfig",
    "SimTactileModel",
    "SimTactileSensor",
    "SimWorld",
    "TactileModelConfig",
    "TrackerModel",
    "TrackerNoiseConfig",
    "ViewCamera",
    "WorldConfig",
    "build_sim",
    "build_sim_rig",
    "default_cameras",
    "make_sim_rig",
    "sim_cameras",
    "tracker_model_for",
]

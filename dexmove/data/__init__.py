"""The DexMove dataset: schema (every array, shape, unit, frame), the zarr episode store, the
mini-batch window reader the networks train from and the LeRobot export."""

from .lerobot import export_lerobot
from .schema import (
    ALL_ARRAYS,
    EPISODE_ARRAYS,
    FRAME_HZ,
    NUM_FINGERS,
    NUM_JOINTS,
    POINT_CLOUD_SIZE,
    STEP_ARRAYS,
    ArraySpec,
)
from .store import Episode, EpisodeStore, config_hash, object_name

__all__ = [
    "ALL_ARRAYS", "ArraySpec", "EPISODE_ARRAYS", "Episode", "EpisodeStore", "FRAME_HZ", "NUM_FINGERS",
    "NUM_JOINTS", "POINT_CLOUD_SIZE", "STEP_ARRAYS", "config_hash", "export_lerobot", "object_name",
]

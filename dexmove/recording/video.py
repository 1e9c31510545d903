"""Write RGB frames to a video file with OpenCV (``mp4v`` for ``.mp4``, ``MJPG`` for ``.avi``).

Runs are filmed by :class:`dexmove_app.viz.video.RunVideo`, which renders the simulated world through a
:class:`hardware.sim.ViewCamera` (never one of the rig's cameras, which would change what the skills
perceive) and writes the frames here; ``dexmove data show`` writes re-simulated episodes here too.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from hardware.errors import ConfigError

FOURCC = {".mp4": "mp4v", ".avi": "MJPG"}


class VideoRecorder:
    """Writes RGB frames (H, W, 3) uint8 to ``path`` at ``fps``."""

    def __init__(self, path: Path, fps: float, size_wh: tuple[int, int]):

        self.path = Path(path)
        self.fps = float(fps)
        suffix = self.path.suffix.lower()
        if suffix not in FOURCC:
            raise ConfigError(f"video file {self.path}: unsupported extension {suffix!r}; use one of {sorted(FOURCC)}")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = cv2.VideoWriter(str(self.path), cv2.VideoWriter_fourcc(*FOURCC[suffix]), float(fps), size_wh)
        if not self._writer.isOpened():
            raise ConfigError(f"cannot open {self.path} for writing a {suffix} video")
        self.frames = 0

    def write(self, rgb: np.ndarray) -> None:

        self._writer.write(cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2BGR))
        self.frames += 1

    def close(self) -> None:
        self._writer.release()

"""Record a camera to a video file while a simulated run advances time.

:class:`RecordingClock` wraps the rig's clock: each time the run lets time pass, the frames due at the
video's rate are captured from one :class:`~hardware.interfaces.DepthCamera` (at the end of that
sleep, so frame times jitter by up to one sleep) and written with OpenCV (``mp4v`` for ``.mp4``,
``MJPG`` for ``.avi``). Any code written against the clock - the dry run,
later the skills - is recorded without knowing it.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from hardware.errors import ConfigError
from hardware.interfaces import Clock, DepthCamera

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


class RecordingClock(Clock):
    """A clock that records ``camera`` into ``recorder`` at the recorder's fps (of clock time)."""

    def __init__(self, clock: Clock, camera: DepthCamera, recorder: VideoRecorder):
        self.clock, self.camera, self.recorder = clock, camera, recorder
        self.period_s = 1.0 / recorder.fps
        self._next_s = clock.now()

    def now(self) -> float:
        return self.clock.now()

    def sleep(self, duration_s: float) -> None:
        """Sleep as asked (never split, so the run is unchanged), then capture the frames now due."""
        self.clock.sleep(duration_s)
        now = self.clock.now()
        if now + 1e-9 >= self._next_s:
            frame = self.camera.capture_color()
            while now + 1e-9 >= self._next_s:  # a long sleep repeats the frame to keep the video's time
                self.recorder.write(frame)
                self._next_s += self.period_s

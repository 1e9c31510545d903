"""A video (and optionally a small GIF) of a simulated run, with the overlay, rendered from the world.

:class:`RunVideo` is a :class:`~.observe.RunObserver`: on every clock tick it writes the frames due at
its rate of *simulated* time, each rendered by a :class:`~hardware.sim.ViewCamera` (never one of the
rig's cameras, so the skill perceives exactly what it would unrecorded) with :func:`~.overlay.draw_overlay`
on top. A long sleep repeats the frame so the video keeps the run's time. The MP4/AVI goes through
:class:`dexmove.recording.video.VideoRecorder` (OpenCV); the GIF, for READMEs and issues, is written by
Pillow at ``gif_fps`` and ``gif_width`` pixels wide, played ``gif_speed`` times faster than real time.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
from PIL import Image

from dexmove.recording.video import VideoRecorder
from hardware.errors import ConfigError
from hardware.sim import SimWorld, ViewCamera

from .observe import RunObserver, RunState
from .overlay import draw_overlay

__all__ = ["RunVideo", "VideoConfig"]


@dataclass(frozen=True)
class VideoConfig:
    """How a run is filmed."""

    camera: str | None = None
    """The world camera to film from (elbow, left, right); None: the elbow camera over the floating wrist,
    the left one over the FR3 (from above the robot's elbow the arm hides the hand)."""
    fps: float = 15.0
    """Video frames per simulated second."""
    overlay: bool = True
    """Draw targets, the phase and the force bars."""
    gif_fps: float = 4.0
    """GIF frames per simulated second."""
    gif_width: int = 400
    """GIF width (px); the height keeps the camera's aspect ratio."""
    gif_speed: float = 2.0
    """The GIF plays this many times faster than the run (simulated time)."""
    gif_colors: int = 64
    """Palette size of the GIF (fewer colours, smaller file)."""

    def __post_init__(self) -> None:
        for name in ("fps", "gif_fps", "gif_speed"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"video: {name} must be > 0, got {getattr(self, name)}")
        if not 16 <= self.gif_width <= 1280:
            raise ConfigError(f"video: gif_width must be in [16, 1280] px, got {self.gif_width}")
        if not 2 <= self.gif_colors <= 256:
            raise ConfigError(f"video: gif_colors must be in [2, 256], got {self.gif_colors}")


class RunVideo(RunObserver):
    """Films ``world`` into ``path`` (.mp4/.avi; None: no video) and ``gif`` (None: no GIF)."""

    def __init__(self, world: SimWorld, path: Path | None, config: VideoConfig | None = None, gif: Path | None = None):
        self.config = cfg = config or VideoConfig()
        if path is None and gif is None:
            raise ConfigError("video: nothing to write (neither a video file nor a GIF)")
        if gif is not None and Path(gif).suffix.lower() != ".gif":
            raise ConfigError(f"GIF file {gif}: the name must end in .gif")
        self.world, self.path, self.gif = world, None if path is None else Path(path), None if gif is None else Path(gif)
        camera = cfg.camera or ("elbow" if world.arm_servo is None else "left")
        self.view = ViewCamera(world, camera)
        self.recorder = None if path is None else VideoRecorder(Path(path), cfg.fps, (self.view.width, self.view.height))
        self._gif_frames: list[Image.Image] = []
        self._gif_size = (cfg.gif_width, max(16, int(round(cfg.gif_width * self.view.height / self.view.width))))
        self._next_video_s = self._next_gif_s = world.time
        self.frames = 0
        """Video frames written so far."""

    def on_tick(self, now_s: float, state: RunState) -> None:
        cfg = self.config
        video_due = self.recorder is not None and now_s + 1e-9 >= self._next_video_s
        gif_due = self.gif is not None and now_s + 1e-9 >= self._next_gif_s
        if not (video_due or gif_due):
            return
        frame = self.view.render()
        if cfg.overlay and self.world.scene is not None:
            draw_overlay(frame, self.view, self.world.scene, state, now_s)
        while self.recorder is not None and now_s + 1e-9 >= self._next_video_s:
            self.recorder.write(frame)
            self.frames += 1
            self._next_video_s += 1.0 / cfg.fps
        if gif_due:
            small = cv2.resize(frame, self._gif_size, interpolation=cv2.INTER_AREA)
            while now_s + 1e-9 >= self._next_gif_s:
                self._gif_frames.append(Image.fromarray(small))
                self._next_gif_s += 1.0 / cfg.gif_fps

    def close(self) -> None:
        try:
            if self.recorder is not None:
                self.recorder.close()
            if self.gif is not None and self._gif_frames:
                write_gif(self.gif, self._gif_frames, self.config)
        finally:
            self.view.close()


def write_gif(path: Path, frames: list[Image.Image], cfg: VideoConfig) -> Path:
    """``frames`` as a looping GIF at ``cfg.gif_fps * cfg.gif_speed`` frames per second, one shared palette."""
    path.parent.mkdir(parents=True, exist_ok=True)
    palette = frames[len(frames) // 2].quantize(colors=cfg.gif_colors, method=Image.Quantize.MEDIANCUT)
    quantized = [f.quantize(palette=palette, dither=Image.Dither.NONE) for f in frames]
    duration_ms = max(20, int(round(1000.0 / (cfg.gif_fps * cfg.gif_speed))))
    quantized[0].save(path, save_all=True, append_images=quantized[1:], duration=duration_ms, loop=0, optimize=True)
    return path


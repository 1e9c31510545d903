"""The observers a command asks for, from its options (``--video``, ``--gif``, ``--rerun``)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from hardware.errors import ConfigError
from hardware.optional import require
from hardware.scene import Scene
from hardware.sim import SimWorld

from .observe import RunObserver, Watch

__all__ = ["make_watch"]


def make_watch(world: SimWorld | None, scene: Scene | None, video: Path | None = None, gif: Path | None = None,
               rerun: Path | None = None, forward: Callable | None = None, video_config=None, prefix: str = "",
               recording_name: str | None = None) -> Watch:
    """A :class:`~.observe.Watch` with a :class:`~.video.RunVideo` (``video`` and/or ``gif``, simulation
    only) and a :class:`~.rerun_log.RerunLog` (``rerun``) of the run on ``world`` (None: the real robot) and
    ``scene``; ``forward`` gets every task event as well."""
    if rerun is not None and Path(rerun).suffix.lower() != ".rrd":  # checked before any file is opened
        raise ConfigError(f"rerun recording {rerun}: the name must end in .rrd")
    observers: list[RunObserver] = []
    try:
        if video is not None or gif is not None:
            if world is None:
                raise ConfigError("--video and --gif film the simulated world; on the real robot record its "
                                  "cameras with their own tools")
            from .video import RunVideo  # lazy: OpenCV and the renderer load only when a video is asked for

            observers.append(RunVideo(world, video, video_config, gif))
        if rerun is not None:
            if scene is None:
                raise ConfigError("--rerun needs a rig with a scene (the table, objects and regions to draw)")
            require("rerun", "--rerun (a rerun recording)")
            from .rerun_log import RerunLog  # lazy: rerun-sdk is optional (the viz extra)

            observers.append(RerunLog(rerun, scene, world, prefix=prefix, recording_name=recording_name))
    except BaseException:
        for o in observers:
            o.close()
        raise
    return Watch(observers, forward)

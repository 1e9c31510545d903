"""Sample data for trying the tactile tools without a sensor: calibration images, press videos, a config.

``dexmove tactile synth DIR`` writes::

    DIR/calib/            reference*.png, press_*.png, presses.json (2 mm sphere presses)
    DIR/<finger>.avi      a lossless (FFV1) 120 fps video per finger: unloaded, press and drag, release
    DIR/tactile.yaml      a USB tactile sensor config whose four fingers play those videos
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import yaml

from hardware.allegro import FINGERS
from hardware.errors import DeviceError

from .calibration import write_calibration_set
from .renderer import Indenter, Press, SensorRenderer

VIDEO_FOURCC = "FFV1"


def press_sequence(renderer: SensorRenderer, num_frames: int, depth_m: float = 0.0012,
                   shear_m: float = 0.0004, polar_rad: float = 0.35, azimuth_rad: float = 0.8,
                   shape: str = "flat") -> list:
    """Frames of a press: unloaded (first quarter), ramp in with a growing drag, hold, release.
    Returns the :class:`~dexmove.tactile.renderer.RenderedFrame` list."""
    n0 = max(1, num_frames // 4)
    out = []
    for i in range(num_frames):
        t = 0.0 if i < n0 else min(1.0, (i - n0) / max(1, num_frames // 4))
        if i > num_frames - max(1, num_frames // 8):
            t = 0.0
        press = Press.at(renderer.model, polar_rad, azimuth_rad, depth_m * t, Indenter(shape),
                         (shear_m * t, 0.5 * shear_m * t))
        out.append(renderer.render([press] if t > 0 else []))
    return out


def write_video(path: str | Path, images: list[np.ndarray], fps: float = 120.0) -> Path:
    """A lossless grayscale video (FFV1 in AVI) of (H, W) uint8 images."""
    path = Path(path)
    h, w = images[0].shape
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*VIDEO_FOURCC), fps, (w, h), isColor=False)
    if not writer.isOpened():
        raise DeviceError(f"cannot write {path}: OpenCV has no {VIDEO_FOURCC} encoder here")
    for img in images:
        writer.write(img)
    writer.release()
    return path


def write_sample_set(directory: str | Path, num_frames: int = 120, seed: int = 0, num_presses: int = 24) -> Path:
    """Everything listed in the module docstring, into ``directory`` (``num_presses`` calibration presses)."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    renderer = SensorRenderer(seed=seed)
    write_calibration_set(renderer, directory / "calib", np.linspace(0.15e-3, 2.0e-3, num_presses),
                          num_reference=4, seed=seed)
    fingers = {}
    for k, f in enumerate(FINGERS):
        frames = press_sequence(renderer, num_frames, depth_m=0.0006 + 0.0003 * k, azimuth_rad=0.8 + k)
        write_video(directory / f"{f}.avi", [fr.image for fr in frames])
        fingers[f] = {"device": f"{f}.avi"}
    cfg = {"lut": "lut.json", "fingers": fingers, "loop_video": True, "stale_after_s": 1.0}
    (directory / "tactile.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))
    return directory

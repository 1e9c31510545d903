"""The vision-based tactile fingertips on USB cameras (paper Appx. A.1): a :class:`TactileSensor` over OpenCV.

Each fingertip is a monochrome OV9281 camera (640x480, 120 fps, single-channel MJPG) opened with
``cv2.VideoCapture`` on the V4L2 backend: the MJPG FOURCC is set **before** the frame size and rate
(V4L2 picks the size list per pixel format), and the size the camera actually delivers is checked.
A finger's ``device`` may also be a video file, which is how the tests (and offline replays) drive the
whole driver. Each finger's frames go through its own
:class:`~hardware.tactile_vision.TactileProcessor` (the calibrated depth table is shared); by default one
after another (``threads: 1``), which measured fastest on a 2-core machine; ``threads`` and ``parallel``
run them side by side on threads or worker processes (see :mod:`hardware.tactile_vision.bank`).

Per-finger device mapping and settings live in a YAML file validated with pydantic::

    lut: calib/tactile_lut.json        # from `dexmove tactile calibrate` (relative to this file)
    fingers:                           # all four: index, middle, ring, thumb
      index:  {device: 0}              # V4L2 index, a device path (/dev/v4l/by-id/...) or a video file
      middle: {device: /dev/video2}
      ring:   {device: 4}
      thumb:  {device: 6}
    fps: 120
    stale_after_s: 0.1

**Timestamps and staleness.** A frame is stamped with ``time.monotonic()`` when it is grabbed (all
fingers are grabbed first, then decoded, to keep them close in time). A camera that returns no frame,
or the same bytes ``max_identical_frames`` times in a row (a frozen driver), delivers nothing new: its
stamp ages and :meth:`read` raises :class:`~hardware.errors.StaleSensorError` once the oldest finger is
older than ``stale_after_s``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from ..allegro import FINGERS
from ..errors import ConfigError, DeviceError
from ..interfaces import TactileSensor
from ..scene.yamlio import read_yaml_file
from ..tactile_layout import TactileScales
from ..tactile_vision import (
    DEFAULT_PARALLEL,
    DepthLUT,
    ProcessedFrame,
    ProcessorConfig,
    ProcessTactileBank,
    SensorModel,
    SensorModelConfig,
    TactileBank,
    TactileProcessor,
    check_frame,
    make_bank,
)
from ..types import TactileFrame

__all__ = ["FingerCamera", "TactileCamera", "TactileUSBConfig", "USBTactileSensor", "from_hardware_config",
           "load_tactile_config"]


class FingerCamera(BaseModel):
    model_config = ConfigDict(extra="forbid")
    device: int | str = Field(description="V4L2 index, device path or video file")


class TactileUSBConfig(BaseModel):
    """The four fingertip cameras and their processing (see the module docstring)."""

    model_config = ConfigDict(extra="forbid")
    fingers: dict[Literal["index", "middle", "ring", "thumb"], FingerCamera]
    lut: str = Field(description="depth lookup table JSON (dexmove tactile calibrate)")
    width: int = Field(640, ge=32, le=4096)
    height: int = Field(480, ge=32, le=4096)
    fps: float = Field(120.0, gt=0, le=1000, allow_inf_nan=False)
    fourcc: str = Field("MJPG", description="pixel format, set before size and fps")
    reference_frames: int = Field(16, ge=1, le=256, description="unloaded frames averaged into the reference")
    stale_after_s: float = Field(0.1, gt=0, le=60.0, allow_inf_nan=False, description="s; video files may need more")
    max_identical_frames: int = Field(30, ge=1, description="identical frames in a row that count as frozen")
    loop_video: bool = Field(False, description="rewind video files at their end instead of failing")
    tracker: Literal["lk", "farneback"] = "lk"
    drift_rate: float = Field(0.0, ge=0, le=1, allow_inf_nan=False, description="reference drift compensation (0 = off)")
    threads: int | None = Field(1, ge=1, le=16, description="threads (or with parallel: processes, worker "
                                                            "processes, at most four) processing the four fingers' "
                                                            "frames side by side (1 thread: one after another, the "
                                                            "fastest on a 2-core machine, see dexmove bench tactile); "
                                                            "null: one per core, at most four")
    parallel: Literal["threads", "processes"] = Field(DEFAULT_PARALLEL, description="run the fingers side by side "
                                                      "on threads or in worker processes (which also run the Python "
                                                      "glue side by side; about a second to start at connect)")

    @field_validator("fourcc")
    @classmethod
    def _four_chars(cls, v: str) -> str:
        if len(v) != 4:
            raise ValueError(f"a FOURCC has 4 characters, got {v!r}")
        return v

    @field_validator("fingers")
    @classmethod
    def _all_fingers(cls, v: dict) -> dict:
        missing = [f for f in FINGERS if f not in v]
        if missing:
            raise ValueError(f"every finger needs a camera; missing: {missing} (fingers: {list(FINGERS)})")
        return v


def _config_error(where: str, exc: ValidationError) -> ConfigError:
    lines = [f"{'.'.join(str(p) for p in e['loc']) or '(top level)'}: {e['msg']}" for e in exc.errors()]
    return ConfigError(f"invalid tactile sensor config {where}:\n  - " + "\n  - ".join(lines))


class TactileConfigError(ConfigError):
    """The tactile sensor's YAML file could not be read; ``problems`` has one line per problem."""

    def __init__(self, path: str, problems: list[str]):
        self.path, self.problems = path, list(problems)
        super().__init__("\n  - ".join([f"invalid tactile sensor config {path}", *self.problems]))


def load_tactile_config(path: str | Path) -> tuple[TactileUSBConfig, Path]:
    """(config, the directory relative paths in it are resolved against) from a YAML file (read with the
    bounds of :mod:`hardware.scene.yamlio`: size, aliases, duplicate keys)."""
    path = Path(path)
    doc = read_yaml_file(path, TactileConfigError, "tactile sensor config")
    doc.refuse_duplicates(TactileConfigError)
    data = doc.data
    try:
        return TactileUSBConfig.model_validate(data if data is not None else {}), path.parent
    except ValidationError as exc:
        raise _config_error(str(path), exc) from None


def _is_file(device: int | str) -> bool:
    return isinstance(device, str) and not device.startswith("/dev/") and not device.isdigit()


class TactileCamera:
    """One fingertip camera (or video file): open with the sensor's settings, grab, decode, stamp."""

    def __init__(self, device: int | str, width: int = 640, height: int = 480, fps: float = 120.0,
                 fourcc: str = "MJPG", loop_video: bool = False, max_identical_frames: int = 30,
                 capture_factory: Callable[..., Any] | None = None, clock: Callable[[], float] = time.monotonic):
        self.device, self.width, self.height, self.fps, self.fourcc = device, width, height, fps, fourcc
        self.loop_video, self.max_identical = loop_video, max_identical_frames
        self._factory, self._clock = capture_factory, clock
        self._cap = None
        self.is_file = _is_file(device)
        self.frame: np.ndarray | None = None
        self.stamp_s = float("-inf")
        self._identical = 0

    def open(self) -> None:

        factory = self._factory or cv2.VideoCapture
        dev = self.device
        if self.is_file:
            if not Path(dev).is_file():
                raise DeviceError(f"tactile camera: video file {dev} does not exist")
            cap = factory(str(dev))
        else:
            index = int(dev) if isinstance(dev, int) or str(dev).isdigit() else str(dev)
            cap = factory(index, cv2.CAP_V4L2)
        if not cap.isOpened():
            raise DeviceError(f"tactile camera {dev!r}: cannot open it (is it plugged in, and is the device "
                              f"index/path right? list cameras with `v4l2-ctl --list-devices`)")
        if not self.is_file:
            # V4L2 chooses the size list per pixel format: the FOURCC goes first, then size, then rate.
            cap.set(cv2.CAP_PROP_FOURCC, cv2.VideoWriter_fourcc(*self.fourcc))
            cap.set(cv2.CAP_PROP_FRAME_WIDTH, self.width)
            cap.set(cv2.CAP_PROP_FRAME_HEIGHT, self.height)
            cap.set(cv2.CAP_PROP_FPS, self.fps)
            # one driver buffer: a 30 Hz reader of a 120 fps camera gets the newest frame, not a queued one
            cap.set(cv2.CAP_PROP_BUFFERSIZE, 1)
            w, h = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
            if (w, h) != (self.width, self.height):
                cap.release()
                raise DeviceError(f"tactile camera {dev!r} delivers {w}x{h}, expected {self.width}x{self.height} "
                                  f"{self.fourcc}; check the camera model and its supported modes")
        self._cap = cap

    def release(self) -> None:
        if self._cap is not None:
            self._cap.release()
            self._cap = None

    def grab(self) -> bool:
        """Grab the next frame (not decoded); False when the camera has nothing new."""

        if self._cap is None:
            raise DeviceError(f"tactile camera {self.device!r} is not open")
        ok = self._cap.grab()
        if not ok and self.is_file:
            if not self.loop_video:
                raise DeviceError(f"tactile video {self.device} ended (set loop_video to rewind it)")
            self._cap.set(cv2.CAP_PROP_POS_FRAMES, 0)
            ok = self._cap.grab()
        self._grab_stamp = self._clock()
        return bool(ok)

    def retrieve(self) -> bool:
        """Decode the grabbed frame into :attr:`frame` (grayscale); False if it is not new."""
        ok, raw = self._cap.retrieve()
        if not ok:
            return False
        frame = check_frame(raw, self.width, self.height, f"tactile camera {self.device!r}")
        if self.frame is not None and np.array_equal(frame, self.frame):
            self._identical += 1
            if self._identical >= self.max_identical:
                return False  # frozen: the same bytes again and again
        else:
            self._identical = 0
        self.frame, self.stamp_s = frame, self._grab_stamp
        return True

    def read(self) -> np.ndarray:
        """Grab and decode one new frame, or DeviceError."""
        if not (self.grab() and self.retrieve()):
            raise DeviceError(f"tactile camera {self.device!r}: no new frame")
        return self.frame


class USBTactileSensor(TactileSensor):
    """Four fingertip cameras + their image pipelines behind the :class:`TactileSensor` interface."""

    def __init__(self, config: TactileUSBConfig, name: str = "tactile_usb", lut: DepthLUT | None = None,
                 base_dir: str | Path = ".", capture_factory: Callable[..., Any] | None = None,
                 clock: Callable[[], float] = time.monotonic, scales: TactileScales | None = None):
        super().__init__(name, scales, config.stale_after_s)
        self.config = config
        self._base = Path(base_dir)
        self._lut = lut
        self._clock = clock
        self.cameras = [TactileCamera(config.fingers[f].device if not _is_file(config.fingers[f].device)
                                      else str(self._base / str(config.fingers[f].device)),
                                      config.width, config.height, config.fps, config.fourcc, config.loop_video,
                                      config.max_identical_frames, capture_factory, clock) for f in FINGERS]
        self.last_processed: list[ProcessedFrame | None] = [None] * len(FINGERS)
        self._readings: list = [None] * len(FINGERS)
        self.bank: TactileBank | ProcessTactileBank | None = None

    def _connect(self) -> None:
        lut = self._lut or DepthLUT.load(self._base / self.config.lut)
        model = SensorModel(SensorModelConfig(width_px=self.config.width, height_px=self.config.height,
                                              fps=self.config.fps))
        pcfg = ProcessorConfig(tracker=self.config.tracker, scales=self.scales, drift_rate=self.config.drift_rate)
        processors = [TactileProcessor(lut, pcfg, model) for _ in FINGERS]  # owned by the bank from here
        workers = self.config.threads
        if self.config.parallel == "processes" and workers is not None:
            workers = min(workers, len(FINGERS))
        self.bank = make_bank(processors, workers, self.config.parallel)
        opened = []
        try:
            for cam in self.cameras:
                cam.open()
                opened.append(cam)
            self._take_reference()
        except BaseException:
            for cam in opened:
                cam.release()
            self.bank.close()
            self.bank = None
            raise

    def _close(self) -> None:
        for cam in self.cameras:
            cam.release()
        if self.bank is not None:
            self.bank.close()
            self.bank = None

    def _take_reference(self) -> None:
        for f, cam in enumerate(self.cameras):
            frames = [cam.read().copy() for _ in range(self.config.reference_frames)]
            found = self.bank.set_reference(f, frames)
            if found.sum() < len(found) // 2:
                raise DeviceError(f"tactile camera {FINGERS[f]} ({cam.device!r}): only {int(found.sum())} of "
                                  f"{len(found)} markers found in the reference image; is the sensor lit and "
                                  f"unloaded, and is this a DexMove fingertip?")
            self._readings[f] = self.bank.process([cam.frame if g == f else None for g in range(len(FINGERS))])[f].reading

    def read(self) -> TactileFrame:
        self.require_connected()
        grabbed = [cam.grab() for cam in self.cameras]
        frames = [cam.frame if ok and cam.retrieve() else None for cam, ok in zip(self.cameras, grabbed, strict=True)]
        for f, out in enumerate(self.bank.process(frames)):  # the four fingers side by side
            if out is not None:
                self.last_processed[f] = out
                self._readings[f] = out.reading
        stamp = min(cam.stamp_s for cam in self.cameras)
        self.check_fresh(stamp, self._clock())
        return TactileFrame(stamp, tuple(self._readings))

    def reset_reference(self) -> None:
        self.require_connected()
        self._take_reference()


def from_hardware_config(options: dict, base_dir: Path) -> USBTactileSensor:
    """The driver from a rig config's ``tactile.options``: either ``{config: tactile.yaml}`` or the
    fields of :class:`TactileUSBConfig` inline (paths relative to the rig config's directory)."""
    if "config" in options:
        extra = sorted(set(options) - {"config"})
        if extra:
            raise ConfigError(f"tactile.options: with 'config' no other options are allowed, got {extra}")
        cfg, cfg_dir = load_tactile_config(Path(base_dir) / str(options["config"]))
        return USBTactileSensor(cfg, base_dir=cfg_dir)
    try:
        cfg = TactileUSBConfig.model_validate(options)
    except ValidationError as exc:
        raise _config_error("(tactile.options of the rig config)", exc) from None
    return USBTactileSensor(cfg, base_dir=base_dir)

"""Allegro joint zero offsets: the encoder readings with the hand held in a known reference pose.

Put the hand in a jig (or by hand against flat stops) at ``reference_rad`` - by default the flat
:data:`hardware.allegro.ZERO_POSE_RAD` - with the driver configured without offsets, and record for a
moment; the offset of each joint is its mean reading minus its reference angle, and the driver then
reports ``angle = reading - offset``. A joint whose readings spread more than ``max_spread_rad`` means
the hand moved: the calibration is refused.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import yaml

from .. import allegro
from ..errors import ConfigError, DeviceError


def zero_offsets_from_samples(samples_rad: np.ndarray, reference_rad: np.ndarray = allegro.ZERO_POSE_RAD,
                              max_spread_rad: float = 0.01) -> np.ndarray:
    """Offsets (16,) rad from raw readings (N, 16) taken at ``reference_rad`` (16,)."""
    s = np.asarray(samples_rad, float)
    if s.ndim != 2 or s.shape[1] != allegro.NUM_JOINTS or s.shape[0] < 1:
        raise ConfigError(f"zero-offset samples must have shape (N, {allegro.NUM_JOINTS}), got {s.shape}")
    spread = s.max(axis=0) - s.min(axis=0)
    moved = np.flatnonzero(spread > max_spread_rad)
    if moved.size:
        names = ", ".join(f"{allegro.JOINT_NAMES[i]} ({np.degrees(spread[i]):.1f} deg)" for i in moved)
        raise DeviceError(f"zero-offset calibration refused: the hand moved while recording ({names}); "
                          "hold it still in the reference pose and retry")
    return s.mean(axis=0) - np.asarray(reference_rad, float)


def measure_zero_offsets(hand, reference_rad: np.ndarray = allegro.ZERO_POSE_RAD, duration_s: float = 0.5,
                         period_s: float = 0.01) -> np.ndarray:
    """Record a connected hand (an AllegroCanHand configured with zero offsets) and return the offsets."""
    if np.any(np.asarray(getattr(hand.config, "zero_offsets_rad", 0.0))):
        raise ConfigError("measure the zero offsets with a hand configured without offsets (zero_offsets_rad = 0)")
    samples = []
    end = time.monotonic() + duration_s
    while time.monotonic() < end:
        samples.append(hand.read_state().positions_rad)
        time.sleep(period_s)
    return zero_offsets_from_samples(np.array(samples), reference_rad)


def write_zero_offsets(path: str | Path, offsets_rad: np.ndarray) -> Path:
    """Write the ``zero_offsets_file`` the hand section of the hardware configuration reads (degrees)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    body = {"zero_offsets_deg": [round(float(v), 4) for v in np.degrees(offsets_rad)],
            "joints": list(allegro.JOINT_NAMES)}
    path.write_text(yaml.safe_dump(body, sort_keys=False))
    return path

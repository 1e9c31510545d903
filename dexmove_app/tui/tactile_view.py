"""The tactile panel's content: per finger, the normal load as a bar and the shear as an arrow and a bar.

:func:`summarize_tactile` reduces a :class:`~hardware.types.TactileFrame` (V: (F=4, 33, 4), G: (4,)) to
the few numbers the panel shows; it runs in the worker thread, next to the sensor read, so only plain
floats cross to the UI thread. :func:`render_tactile` draws them (a pure function, tested without a
terminal).

* **normal**: G, the indentation depth D_sensor (m), as a bar of full scale ``TactileScales.depth_scale_m``
  (3 mm), with the force estimate (N) where the sensor gives one;
* **shear**: the markers' shear vectors (channels 0-1, unit direction, times channel 2, the magnitude in
  [0, 1]) averaged over the markers in contact, drawn as an arrow in the fingertip frame's (e1, e2) plane
  and a bar of its magnitude.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from rich.text import Text

from hardware import allegro
from hardware.tactile_layout import TactileScales
from hardware.types import TactileFrame

__all__ = ["FingerTouch", "bar", "render_tactile", "shear_arrow", "summarize_tactile"]

ARROWS = "→↗↑↖←↙↓↘"
"""Arrow per 45 deg sector, counter-clockwise from +e1."""


@dataclass(frozen=True)
class FingerTouch:
    """One finger's touch, reduced for display."""

    finger: str
    depth_m: float
    """G: indentation depth (m)."""
    normal_force_n: float
    """Estimated normal force (N); NaN where the sensor does not give one."""
    shear: tuple[float, float]
    """Mean shear vector over the loaded markers, fingertip (e1, e2) plane, normalised to [0, 1]."""
    in_contact: bool

    @property
    def shear_magnitude(self) -> float:
        return float(math.hypot(*self.shear))


def summarize_tactile(frame: TactileFrame) -> list[FingerTouch]:
    """Per finger (index, middle, ring, thumb): G, force, mean shear vector, contact flag."""
    out = []
    for name, reading in zip(allegro.FINGERS, frame.fingers, strict=True):
        v = np.asarray(reading.field, dtype=float)  # (33, 4)
        valid = np.asarray(reading.marker_valid, dtype=bool)
        shear_xy = v[:, 0:2] * v[:, 2:3]
        loaded = valid & (v[:, 2] > 0)
        mean = shear_xy[loaded].mean(axis=0) if loaded.any() else np.zeros(2)
        out.append(FingerTouch(name, float(reading.depth_m), float(reading.normal_force_n),
                               (float(mean[0]), float(mean[1])), bool(reading.in_contact)))
    return out


def bar(fraction: float, width: int) -> str:
    """A horizontal bar of ``width`` cells, ``fraction`` (clipped to [0, 1]) of it filled, in eighths."""
    if not math.isfinite(fraction):
        fraction = 0.0
    eighths = int(round(min(max(fraction, 0.0), 1.0) * width * 8))
    full, part = divmod(eighths, 8)
    partial = " ▏▎▍▌▋▊▉"[part] if part else ""
    return ("█" * full + partial).ljust(width)


def shear_arrow(shear: tuple[float, float], min_magnitude: float = 0.02) -> str:
    """The arrow nearest the shear direction, or ``·`` when the shear is below ``min_magnitude``."""
    sx, sy = shear
    if math.hypot(sx, sy) < min_magnitude:
        return "·"
    sector = int(round(math.atan2(sy, sx) / (math.pi / 4))) % 8
    return ARROWS[sector]


def render_tactile(touches: list[FingerTouch], width: int = 40, scales: TactileScales | None = None) -> Text:
    """One line per finger: name, normal bar and value, shear arrow, bar and value."""
    sc = scales or TactileScales()
    bar_w = max(4, (width - 30) // 2)
    text = Text(no_wrap=True, overflow="crop")
    for i, t in enumerate(touches):
        style = "bold green" if t.in_contact else "dim"
        text.append(f"{t.finger:<7}", style)
        text.append(bar(t.depth_m / sc.depth_scale_m, bar_w), "cyan")
        load = f"{t.normal_force_n:4.1f} N" if math.isfinite(t.normal_force_n) else f"{t.depth_m * 1e3:4.1f}mm"
        text.append(f" {load} ")
        text.append(shear_arrow(t.shear), "bold magenta")
        text.append(" ")
        text.append(bar(t.shear_magnitude, bar_w), "magenta")
        text.append(f" {t.shear_magnitude:.2f}")
        if i < len(touches) - 1:
            text.append("\n")
    return text

"""What a recorded frame shows on top of the rendered scene: regions and target outlines, the phase, and
per-finger force bars.

:func:`draw_overlay` draws in place on an RGB frame from a :class:`~hardware.sim.ViewCamera` (OpenCV,
anti-aliased): the scene's regions as thin grey rectangles on the table, each target as the object's own
outline at its target pose (the object being moved in green, the others in yellow, named), a banner
with the simulated time, the phase and the object being moved, and one bar per finger (index, middle,
ring, thumb) for the measured indentation G with the planned G as a white tick. The bars are full at
:data:`FORCE_FULL_SCALE_MM`.
"""

from __future__ import annotations

import cv2
import numpy as np

from hardware.allegro import FINGERS
from hardware.errors import RegistryError
from hardware.scene import Scene
from hardware.sim import ViewCamera
from hardware.tactile_layout import TactileScales

from .observe import RunState

__all__ = ["FORCE_FULL_SCALE_MM", "draw_overlay"]

FORCE_FULL_SCALE_MM = TactileScales().depth_scale_m * 1e3
"""Indentation (mm) at which a force bar is full: the tactile field's own full scale (3 mm)."""
TARGET_Z_M = 0.002
"""Height of the drawn outlines above the table top (m), so the table does not hide them."""
ACTIVE_RGB = (60, 220, 90)
OTHER_RGB = (250, 210, 40)
REGION_RGB = (150, 150, 150)
FONT = cv2.FONT_HERSHEY_SIMPLEX


def _polyline(frame: np.ndarray, view: ViewCamera, xy: np.ndarray, rgb: tuple[int, int, int], thick: int) -> None:
    pts = np.column_stack([xy, np.full(len(xy), TARGET_Z_M)])
    uv, front = view.project(pts)
    if front.all():
        cv2.polylines(frame, [np.round(uv).astype(np.int32)], True, rgb, thick, cv2.LINE_AA)


def _text(frame: np.ndarray, text: str, org: tuple[int, int], scale: float, rgb=(255, 255, 255)) -> None:
    thick = max(1, int(round(2 * scale)))
    cv2.putText(frame, text, org, FONT, scale, (0, 0, 0), thick + 2, cv2.LINE_AA)
    cv2.putText(frame, text, org, FONT, scale, rgb, thick, cv2.LINE_AA)


def draw_targets(frame: np.ndarray, view: ViewCamera, scene: Scene, state: RunState) -> None:
    """Regions, then every target outline with its object's name."""
    scale = frame.shape[0] / 480
    for r in scene.regions:
        (cx, cy), (sx, sy) = r.center, r.size
        _polyline(frame, view, np.array([[cx - sx / 2, cy - sy / 2], [cx + sx / 2, cy - sy / 2],
                                         [cx + sx / 2, cy + sy / 2], [cx - sx / 2, cy + sy / 2]]), REGION_RGB, 1)
    for name, pose in state.targets.items():
        try:
            outline = scene.object(name).footprint(pose)
        except RegistryError:  # not an object of this scene: nothing to outline
            continue
        rgb = ACTIVE_RGB if name == state.active else OTHER_RGB
        _polyline(frame, view, outline, rgb, max(1, int(round(2 * scale))))
        uv, front = view.project(np.array([[pose.x, pose.y, TARGET_Z_M]]))
        if front[0]:
            _text(frame, name, (int(uv[0, 0]) - int(20 * scale), int(uv[0, 1]) + int(5 * scale)), 0.45 * scale, rgb)


def draw_banner(frame: np.ndarray, state: RunState, now_s: float) -> None:
    """Top left: simulated time, the phase and the object being moved."""
    scale = frame.shape[0] / 480
    what = " ".join(p for p in (state.phase or "idle", state.active or "") if p)
    _text(frame, f"t = {now_s:5.1f} s   {what}", (int(10 * scale), int(26 * scale)), 0.7 * scale)


def draw_force_bars(frame: np.ndarray, state: RunState) -> None:
    """Bottom right: one bar per finger, measured G (green in contact, grey otherwise), planned G as a tick."""
    h, w = frame.shape[:2]
    scale = h / 480
    bar_w, gap, bar_h = int(18 * scale), int(8 * scale), int(90 * scale)
    x0 = w - len(FINGERS) * (bar_w + gap) - int(6 * scale)
    y_base = h - int(28 * scale)
    for k, finger in enumerate(FINGERS):
        x = x0 + k * (bar_w + gap)
        cv2.rectangle(frame, (x, y_base - bar_h), (x + bar_w, y_base), (40, 40, 40), -1)
        frac = float(np.clip(state.force_mm[k] / FORCE_FULL_SCALE_MM, 0.0, 1.0))
        rgb = ACTIVE_RGB if state.in_contact[k] else (170, 170, 170)
        cv2.rectangle(frame, (x, y_base - int(round(frac * bar_h))), (x + bar_w, y_base), rgb, -1)
        if state.planned_force_mm is not None:
            p = float(np.clip(state.planned_force_mm[k] / FORCE_FULL_SCALE_MM, 0.0, 1.0))
            y = y_base - int(round(p * bar_h))
            cv2.line(frame, (x - 2, y), (x + bar_w + 2, y), (255, 255, 255), max(1, int(round(2 * scale))))
        _text(frame, finger[0].upper(), (x + int(3 * scale), y_base + int(20 * scale)), 0.5 * scale)
    _text(frame, "G", (x0 - int(22 * scale), y_base - bar_h + int(14 * scale)), 0.5 * scale)


def draw_overlay(frame: np.ndarray, view: ViewCamera, scene: Scene, state: RunState, now_s: float) -> np.ndarray:
    """Targets, banner and force bars drawn on ``frame`` (H, W, 3) uint8 RGB, in place; returns it."""
    draw_targets(frame, view, scene, state)
    draw_banner(frame, state, now_s)
    draw_force_bars(frame, state)
    return frame

"""The ``dexmove tactile view`` picture: marker displacement arrows over the frame, beside the depth map."""

from __future__ import annotations

import cv2
import numpy as np

from hardware.tactile_vision import ProcessedFrame, TactileProcessor

ARROW_GAIN = 4.0
"""Arrows are drawn this many times longer than the displacement."""


def overlay(processor: TactileProcessor, frame: np.ndarray, processed: ProcessedFrame,
            depth_full_scale_m: float = 0.002) -> np.ndarray:
    """(H, 2 W, 3) uint8 BGR: the frame with arrows (green: tracked, red cross: flagged invalid) and the
    indentation map (turbo colours, 0 to ``depth_full_scale_m``) with the peak marked and G printed."""
    img = cv2.cvtColor(processor.check(frame), cv2.COLOR_GRAY2BGR)
    ref = processor.reference_px
    for k in range(len(ref)):
        p0 = tuple(int(round(x)) for x in ref[k])
        if processed.reading.marker_valid[k]:
            p1 = tuple(int(round(x)) for x in ref[k] + ARROW_GAIN * processed.displacement_px[k])
            cv2.arrowedLine(img, p0, p1, (0, 220, 0), 2, cv2.LINE_AA, tipLength=0.3)
        else:
            cv2.drawMarker(img, p0, (0, 0, 255), cv2.MARKER_TILTED_CROSS, 14, 2)
    h, w = img.shape[:2]
    depth = processor.depth.depth_map()
    col = cv2.applyColorMap(np.clip(depth / depth_full_scale_m * 255, 0, 255).astype(np.uint8), cv2.COLORMAP_TURBO)
    col[~processor.depth.cap] = 0
    dh, dw = depth.shape
    panel = np.zeros_like(img)
    scale = h / dh
    big = cv2.resize(col, (int(dw * scale), h), interpolation=cv2.INTER_NEAREST)
    x0 = (w - big.shape[1]) // 2
    panel[:, x0:x0 + big.shape[1]] = big
    r = processed.reading
    if r.in_contact:
        pu, pv = processed.peak_px
        px = int(round(x0 + (pu - processor.depth.map_to_image(0, 0)[0]) * big.shape[1] / (dw * processor.depth.config.scale)))
        cv2.drawMarker(panel, (px, int(round(pv))), (255, 255, 255), cv2.MARKER_CROSS, 16, 2)
    text = (f"G {r.depth_m * 1e3:.3f} mm  F {r.normal_force_n:.2f} N  markers {int(r.marker_valid.sum())}/"
            f"{len(r.marker_valid)}")
    cv2.putText(panel, text, (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (255, 255, 255), 1, cv2.LINE_AA)
    cv2.putText(img, f"arrows x{ARROW_GAIN:g}", (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (0, 220, 0), 1, cv2.LINE_AA)
    return np.concatenate([img, panel], axis=1)

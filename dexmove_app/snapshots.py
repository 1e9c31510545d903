"""PNG snapshots from the rig's depth cameras (colour, depth and segmentation side by side)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from PIL import Image

from hardware.rig import Rig

_PALETTE = np.array([[40, 40, 40], [230, 25, 75], [60, 180, 75], [255, 225, 25], [0, 130, 200], [245, 130, 48],
                     [145, 30, 180], [70, 240, 240], [240, 50, 230], [210, 245, 60], [250, 190, 212]], dtype=np.uint8)


def _depth_rgb(depth: np.ndarray) -> np.ndarray:
    """Depth (m) as a colour image: near is warm, far is cool (range: the nearer 60% of valid pixels,
    so the table and objects use the colours and the distant floor saturates); invalid pixels black."""

    valid = depth > 0
    out = np.zeros((*depth.shape, 3), dtype=np.uint8)
    if valid.any():
        lo, hi = np.percentile(depth[valid], [1, 60])
        g = np.clip((depth - lo) / max(hi - lo, 1e-6), 0, 1)
        out = cv2.applyColorMap((255 * (1 - g)).astype(np.uint8), cv2.COLORMAP_TURBO)[..., ::-1].copy()
        out[~valid] = 0
    return out


def camera_panel(rig: Rig) -> np.ndarray:
    """One image (rows: cameras; columns: colour, depth, segmentation), uint8 (H, W, 3)."""
    rows = []
    for cam in rig.cameras.values():
        f = cam.capture()
        seg = f.segmentation if f.segmentation is not None else np.zeros(f.depth_m.shape, int)
        rows.append(np.concatenate([f.color, _depth_rgb(f.depth_m), _PALETTE[seg % len(_PALETTE)]], axis=1))
    return np.concatenate(rows, axis=0)


def save_camera_snapshots(rig: Rig, out: Path, prefix: str = "snapshot") -> list[Path]:
    """Write ``<out>/<prefix>_<camera>.png`` (colour) per camera and a combined panel; return the paths."""

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, cam in rig.cameras.items():
        p = out / f"{prefix}_{name}.png"
        Image.fromarray(cam.capture().color).save(p)
        paths.append(p)
    p = out / f"{prefix}_panel.png"
    Image.fromarray(camera_panel(rig)).save(p)
    paths.append(p)
    return paths


def save_panel(rig: Rig, path: Path) -> Path:

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(camera_panel(rig)).save(path)
    return path

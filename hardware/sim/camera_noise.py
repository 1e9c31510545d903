"""What a real RGB-D camera and its mask source get wrong, for the simulated depth cameras (seeded).

The renderer's depth and segmentation are exact; a RealSense D435 and a mask provider are not.
:func:`corrupt_frame` applies, per capture, in this order (metres, pixels):

1. **Range**: depth outside ``[min_range_m, max_range_m]`` is invalid (0), as the D435's minimum Z.
2. **Depth noise** growing with the square of the distance, the stereo RMS error
   ``sigma_z = z^2 * subpixel / (focal_px * baseline_m)`` (Intel's depth-accuracy formula, D435: 50 mm
   baseline, 0.08 subpixel RMS, i.e. about 2 mm at 0.7 m), per pixel and independent.
3. **Missing pixels at depth edges**: within ``edge_band_px`` of a jump of more than ``edge_jump_m``
   between neighbouring pixels, a pixel is invalid with probability ``edge_dropout_prob`` (stereo
   occlusion shadows and the flying pixels the depth filters remove); elsewhere with ``dropout_prob``.
4. **Quantisation** to ``depth_unit_m`` (the D435's default depth unit, 1 mm).
5. **Mask errors** of the object masks (the segmentation channel that stands in for the mask source):
   every object's boundary moved in or out by up to ``mask_boundary_px`` (seeded per object and
   capture), an object missed in a view with probability ``mask_miss_prob``, and two objects closer than
   ``mask_merge_px`` in the image merged into one mask with probability ``mask_merge_prob``.

Not modelled: dark and shiny surfaces (the scenes carry no material reflectance), spatially correlated
noise, colour exposure and white balance. Sources and figures: docs/hardware.md, "Simulated depth cameras: perception and sensor errors".
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..errors import ConfigError
from ..types import CameraIntrinsics

__all__ = ["CameraNoiseConfig", "corrupt_frame"]


@dataclass(frozen=True)
class CameraNoiseConfig:
    """Depth and mask errors of a simulated camera (see the module docstring); ``ideal()`` has none."""

    min_range_m: float = 0.2
    max_range_m: float = 3.0
    baseline_m: float = 0.050
    subpixel: float = 0.08
    edge_jump_m: float = 0.015
    edge_band_px: int = 1
    edge_dropout_prob: float = 0.5
    dropout_prob: float = 0.002
    depth_unit_m: float = 0.001
    mask_boundary_px: int = 1
    mask_miss_prob: float = 0.03
    mask_merge_px: int = 3
    mask_merge_prob: float = 0.5

    def __post_init__(self) -> None:
        for name in ("min_range_m", "baseline_m", "subpixel", "edge_jump_m", "depth_unit_m"):
            if getattr(self, name) < 0:
                raise ConfigError(f"CameraNoiseConfig.{name} must be >= 0, got {getattr(self, name)}")
        for name in ("edge_dropout_prob", "dropout_prob", "mask_miss_prob", "mask_merge_prob"):
            if not 0 <= getattr(self, name) <= 1:
                raise ConfigError(f"CameraNoiseConfig.{name} must be in [0, 1], got {getattr(self, name)}")
        if self.max_range_m <= self.min_range_m or min(self.edge_band_px, self.mask_boundary_px, self.mask_merge_px) < 0:
            raise ConfigError("CameraNoiseConfig: max_range_m must exceed min_range_m and the pixel widths be >= 0")

    @classmethod
    def ideal(cls) -> CameraNoiseConfig:
        """The renderer's exact depth and segmentation (what every figure before issue 26 saw)."""
        return cls(min_range_m=0.0, max_range_m=1e9, subpixel=0.0, edge_dropout_prob=0.0, dropout_prob=0.0,
                   depth_unit_m=0.0, mask_boundary_px=0, mask_miss_prob=0.0, mask_merge_prob=0.0)

    @property
    def is_ideal(self) -> bool:
        return self == CameraNoiseConfig.ideal()


def corrupt_frame(depth_m: np.ndarray, seg: np.ndarray, k: CameraIntrinsics, cfg: CameraNoiseConfig,
                  rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Corrupted copies of ``depth_m`` (H, W) float32 metres (0 = invalid) and ``seg`` (H, W) int32 object
    ids (0 = none) by ``cfg``, drawing from ``rng``; the inputs themselves when ``cfg`` is ideal."""
    if cfg.is_ideal:
        return depth_m, seg
    depth = _noisy_depth(depth_m, k, cfg, rng)
    return depth, _noisy_masks(seg, cfg, rng)


def _noisy_depth(depth_m: np.ndarray, k: CameraIntrinsics, cfg: CameraNoiseConfig,
                 rng: np.random.Generator) -> np.ndarray:
    z = depth_m.astype(np.float32)
    valid = (z >= cfg.min_range_m) & (z <= cfg.max_range_m)
    flat = valid.reshape(-1)  # a view: a pixel dropped here is dropped from ``valid``
    edges = np.flatnonzero(_depth_edges(z, valid, cfg.edge_jump_m, cfg.edge_band_px).ravel())
    flat[edges[rng.random(len(edges), dtype=np.float32) < cfg.edge_dropout_prob]] = False
    n_drop = rng.binomial(flat.size, cfg.dropout_prob) if cfg.dropout_prob > 0 else 0  # sparse: no per-pixel draw
    flat[rng.integers(0, flat.size, n_drop)] = False
    noisy = z
    if cfg.baseline_m > 0 and cfg.subpixel > 0:
        noisy = z + (z * z) * np.float32(cfg.subpixel / (k.fx * cfg.baseline_m)) * \
            rng.standard_normal(z.shape, dtype=np.float32)
    if cfg.depth_unit_m > 0:
        noisy = np.round(noisy / np.float32(cfg.depth_unit_m)) * np.float32(cfg.depth_unit_m)
    return np.where(valid & (noisy > 0), noisy, np.float32(0.0)).astype(np.float32, copy=False)


def _depth_edges(z: np.ndarray, valid: np.ndarray, jump_m: float, band_px: int) -> np.ndarray:
    """(H, W) bool: pixels within ``band_px`` of a depth jump larger than ``jump_m`` between neighbours."""
    zz = np.where(valid, z, 0.0)
    jump = np.zeros(z.shape, dtype=bool)
    dx = np.abs(np.diff(zz, axis=1)) > jump_m
    dy = np.abs(np.diff(zz, axis=0)) > jump_m
    jump[:, 1:] |= dx
    jump[:, :-1] |= dx
    jump[1:, :] |= dy
    jump[:-1, :] |= dy
    if band_px > 1:
        jump = cv2.dilate(jump.astype(np.uint8), np.ones((2 * band_px - 1, 2 * band_px - 1), np.uint8)).astype(bool)
    return jump


def _noisy_masks(seg: np.ndarray, cfg: CameraNoiseConfig, rng: np.random.Generator) -> np.ndarray:
    """Object ids with moved boundaries, misses and merges (see the module docstring). Each object is
    worked on in its bounding box (plus the widths involved), not the whole image."""
    from scipy.ndimage import (
        find_objects,  # lazy: scipy.ndimage takes about 1 s to import; only noisy masks need it
    )

    pad = cfg.mask_boundary_px + cfg.mask_merge_px + 1
    h, w = seg.shape
    boxes = {}
    for i, sl in enumerate(find_objects(seg), start=1):
        if sl is not None:
            boxes[i] = (slice(max(sl[0].start - pad, 0), min(sl[0].stop + pad, h)),
                        slice(max(sl[1].start - pad, 0), min(sl[1].stop + pad, w)))
    out = np.zeros_like(seg)
    masks: dict[int, np.ndarray | None] = {}
    for i, box in boxes.items():
        m = (seg[box] == i).astype(np.uint8)
        shift = int(rng.integers(-cfg.mask_boundary_px, cfg.mask_boundary_px + 1)) if cfg.mask_boundary_px else 0
        missed = rng.random() < cfg.mask_miss_prob
        if shift:
            kernel = np.ones((2 * abs(shift) + 1, 2 * abs(shift) + 1), np.uint8)
            m = cv2.dilate(m, kernel) if shift > 0 else cv2.erode(m, kernel)
        masks[i] = None if missed else m.astype(bool)
        if masks[i] is not None:
            view = out[box]
            view[masks[i] & (view == 0)] = i
    if cfg.mask_merge_prob > 0 and cfg.mask_merge_px > 0:
        kernel = np.ones((2 * cfg.mask_merge_px + 1, 2 * cfg.mask_merge_px + 1), np.uint8)
        for a, box in boxes.items():
            if masks[a] is None:
                continue
            near = cv2.dilate(masks[a].astype(np.uint8), kernel).astype(bool)
            for b in boxes:
                if b <= a or masks[b] is None:
                    continue
                touching = near & (out[box] == b)
                if touching.any() and rng.random() < cfg.mask_merge_prob:
                    out[out == b] = a  # one mask for both: the neighbour is labelled as the object
    return out

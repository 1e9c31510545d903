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
4. **Dark surfaces**: an object whose colour's relative luminance L is below ``dark_luminance`` loses each
   of its pixels with probability ``dark_dropout_prob * (1 - L / dark_luminance)`` (little of the IR
   pattern comes back from black plastic).
5. **Quantisation** to ``depth_unit_m`` (the D435's default depth unit, 1 mm).
6. **Mask errors** of the object masks (the segmentation channel that stands in for the mask source):
   every object's boundary moved in or out by up to ``mask_boundary_px`` (seeded per object and
   capture), an object missed in a view with probability ``mask_miss_prob``, and two objects closer than
   ``mask_merge_px`` in the image merged into one mask with probability ``mask_merge_prob``.

Colour frames (:func:`corrupt_color`) get a white balance per camera (each channel's gain drawn once,
``white_balance_sigma``) and an exposure per capture (a common gain, ``exposure_sigma``).

Not modelled: shiny surfaces (the scenes carry no material reflectance) and spatially correlated noise. Sources and figures: docs/hardware.md, "Simulated depth cameras: perception and sensor errors".
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..errors import ConfigError
from ..types import CameraIntrinsics

__all__ = ["CameraNoiseConfig", "corrupt_color", "corrupt_frame"]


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
    dark_luminance: float = 0.2
    """Objects with a colour of lower relative luminance (0 black .. 1 white) lose depth pixels."""
    dark_dropout_prob: float = 0.3
    """Share of a black object's pixels without depth (it falls linearly to 0 at ``dark_luminance``)."""
    exposure_sigma: float = 0.05
    """Relative RMS of the colour frames' common gain, per capture (auto-exposure hunting)."""
    white_balance_sigma: float = 0.03
    """Relative RMS of each colour channel's gain, drawn once per camera."""

    def __post_init__(self) -> None:
        for name in ("min_range_m", "baseline_m", "subpixel", "edge_jump_m", "depth_unit_m"):
            if getattr(self, name) < 0:
                raise ConfigError(f"CameraNoiseConfig.{name} must be >= 0, got {getattr(self, name)}")
        for name in ("exposure_sigma", "white_balance_sigma"):
            if getattr(self, name) < 0:
                raise ConfigError(f"CameraNoiseConfig.{name} must be >= 0, got {getattr(self, name)}")
        for name in ("edge_dropout_prob", "dropout_prob", "mask_miss_prob", "mask_merge_prob", "dark_luminance",
                     "dark_dropout_prob"):
            if not 0 <= getattr(self, name) <= 1:
                raise ConfigError(f"CameraNoiseConfig.{name} must be in [0, 1], got {getattr(self, name)}")
        if self.max_range_m <= self.min_range_m or min(self.edge_band_px, self.mask_boundary_px, self.mask_merge_px) < 0:
            raise ConfigError("CameraNoiseConfig: max_range_m must exceed min_range_m and the pixel widths be >= 0")

    @classmethod
    def ideal(cls) -> CameraNoiseConfig:
        """The renderer's exact depth and segmentation (what every figure before issue 26 saw)."""
        return cls(min_range_m=0.0, max_range_m=1e9, subpixel=0.0, edge_dropout_prob=0.0, dropout_prob=0.0,
                   depth_unit_m=0.0, mask_boundary_px=0, mask_miss_prob=0.0, mask_merge_prob=0.0,
                   dark_dropout_prob=0.0, exposure_sigma=0.0, white_balance_sigma=0.0)

    @property
    def is_ideal(self) -> bool:
        return self == CameraNoiseConfig.ideal()


def corrupt_frame(depth_m: np.ndarray, seg: np.ndarray, k: CameraIntrinsics, cfg: CameraNoiseConfig,
                  rng: np.random.Generator, luminance: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Corrupted copies of ``depth_m`` (H, W) float32 metres (0 = invalid) and ``seg`` (H, W) int32 object
    ids (0 = none) by ``cfg``, drawing from ``rng``; the inputs themselves when ``cfg`` is ideal.
    ``luminance`` (K + 1,): each id's colour luminance in [0, 1] (index 0, the background, unused); None:
    no dark surfaces."""
    if cfg.is_ideal:
        return depth_m, seg
    depth = _noisy_depth(depth_m, k, cfg, rng)
    if luminance is not None and cfg.dark_dropout_prob > 0:
        depth = _dark_holes(depth, seg, luminance, cfg, rng)
    return depth, _noisy_masks(seg, cfg, rng)


def relative_luminance(rgb: np.ndarray) -> np.ndarray:
    """Relative luminance (..., ) in [0, 1] of linear RGB colours (..., 3) in [0, 1] (ITU-R BT.709 weights)."""
    return np.asarray(rgb, dtype=float)[..., :3] @ np.array([0.2126, 0.7152, 0.0722])


def _dark_holes(depth: np.ndarray, seg: np.ndarray, luminance: np.ndarray, cfg: CameraNoiseConfig,
                rng: np.random.Generator) -> np.ndarray:
    """``depth`` with the pixels of dark objects dropped (see the module docstring)."""
    p = cfg.dark_dropout_prob * np.clip(1.0 - np.asarray(luminance, dtype=np.float32) / cfg.dark_luminance, 0.0, 1.0)
    p[0] = 0.0
    if not p.any():
        return depth
    ids = np.flatnonzero(p[np.clip(seg.ravel(), 0, len(p) - 1)] > 0)
    drop = ids[rng.random(len(ids), dtype=np.float32) < p[seg.ravel()[ids]]]
    out = depth.copy()
    out.reshape(-1)[drop] = 0.0
    return out


def corrupt_color(rgb: np.ndarray, white_balance: np.ndarray, cfg: CameraNoiseConfig,
                  rng: np.random.Generator) -> np.ndarray:
    """``rgb`` (H, W, 3) uint8 through the camera's channel gains ``white_balance`` (3,) and one exposure
    gain drawn from ``rng``; the input itself when there are none."""
    if cfg.exposure_sigma == 0 and cfg.white_balance_sigma == 0:
        return rgb
    gain = white_balance * max(0.0, 1.0 + float(rng.normal(0.0, cfg.exposure_sigma)))
    return np.clip(np.rint(rgb.astype(np.float32) * gain.astype(np.float32)), 0, 255).astype(np.uint8)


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

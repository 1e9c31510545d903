"""Calibration of the depth lookup table from presses of a sphere of known size and depth (Appx. A.2).

Following Lin et al. (2023), a 2 mm diameter spherical indenter is pressed into the elastomer to known
depths. For each press image the contact centre is found (the brightness bump's centroid) and every
unmasked pixel inside the contact gets its *true* indentation from the sphere's geometry (the same
sphere-cap intersection the renderer uses); pairing it with the pixel's relative brightness change gives
many (difference, depth) samples per press. They are binned by depth, the median difference taken per
bin, made monotonic, and written as a :class:`~hardware.tactile_vision.DepthLUT`.

**Image set** (``dexmove tactile calibrate --images DIR``)::

    DIR/reference*.png     one or more unloaded frames (averaged)
    DIR/presses.json       {"indenter_diameter_mm": 2.0,
                            "presses": [{"image": "press_000.png", "depth_mm": 0.5}, ...]}
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from hardware.errors import ConfigError
from hardware.tactile_vision import DepthConfig, DepthEstimator, DepthLUT, SensorModel, check_frame
from hardware.tactile_vision.segmentation import match_to_layout, segment_markers

from .renderer import Indenter, Press, SensorRenderer


def _sphere_indentation(normals: np.ndarray, centre: np.ndarray, depth_m: float, radius_m: float,
                        sphere_diameter_m: float) -> np.ndarray:
    rs = 0.5 * sphere_diameter_m
    dist = radius_m + rs - depth_m
    b = (normals @ centre) * dist
    disc = b * b - dist * dist + rs * rs
    s = b - np.sqrt(np.maximum(disc, 0.0))
    return np.where((disc >= 0) & (b > 0), np.clip(radius_m - s, 0.0, depth_m), 0.0)


def calibrate_lut(reference: Sequence[np.ndarray], presses: Sequence[tuple[np.ndarray, float]],
                  indenter_diameter_m: float = 0.002, model: SensorModel | None = None,
                  bin_m: float = 0.05e-3, source: str = "") -> DepthLUT:
    """A lookup table from unloaded ``reference`` frames and ``presses`` [(image, depth_m), ...]."""
    model = model or SensorModel()
    c = model.config
    if not reference:
        raise ConfigError("calibration: no reference (unloaded) frame given")
    if len(presses) < 3:
        raise ConfigError(f"calibration: need at least 3 press images of known depth, got {len(presses)}")
    ref = np.mean([check_frame(f, c.width_px, c.height_px, f"reference frame {i}").astype(np.float32)
                   for i, f in enumerate(reference)], axis=0)
    ref_u8 = np.rint(ref).astype(np.uint8)
    markers, _ = match_to_layout(segment_markers(ref_u8), model.marker_px, 10.0)
    identity = DepthLUT(np.array([-10.0, 10.0]), np.array([0.0, 1.0]))  # the raw difference, unused
    est = DepthEstimator(model, identity, DepthConfig(smooth_sigma_px=0.0))
    est.set_reference(ref_u8, markers)
    normals = est.map_normals()
    rels, depths = [np.zeros(1)], [np.zeros(1)]
    skipped: list[int] = []
    for i, (img, depth_m) in enumerate(presses):
        img = check_frame(img, c.width_px, c.height_px, f"press image {i}")
        if not 0 < depth_m < c.radius_m:
            raise ConfigError(f"calibration: press {i} depth {depth_m * 1e3:.3f} mm is out of range")
        rel = est.relative_difference(img, markers)
        mask = est.last_mask
        smooth = cv2.GaussianBlur(rel, (0, 0), 1.5)
        peak = float(smooth.max())
        if peak <= 0.02:
            raise ConfigError(f"calibration: press {i} ({depth_m * 1e3:.2f} mm) shows no brightness change; "
                              f"is the image a press of the same sensor as the reference?")
        sel = (smooth >= 0.5 * peak) & est.cap  # inpainted pixels too: excluding them skews the centroid
        w = smooth[sel] - 0.5 * peak
        centre = (normals[sel] * w[:, None]).sum(0)
        centre /= np.linalg.norm(centre)
        u, v = est.image_to_map(model.project(centre)[None, :])
        if mask[v[0], u[0]]:
            skipped.append(i)  # centred on a marker: the centre cannot be located reliably
            continue
        true = _sphere_indentation(normals, centre, depth_m, c.radius_m, indenter_diameter_m)
        use = (true >= 0.6 * depth_m) & ~mask & est.cap  # the steep contact edge mixes in by blur
        if use.sum() < 8:
            skipped.append(i)
            continue
        rels.append(rel[use].astype(float))
        depths.append(true[use])
    if len(rels) - 1 < 3:
        raise ConfigError(f"calibration: only {len(rels) - 1} of {len(presses)} presses were usable (presses "
                          f"{skipped} are centred on a marker or too small); add presses between the markers")
    rel_all, d_all = np.concatenate(rels), np.concatenate(depths)
    edges = np.arange(0.0, d_all.max() + bin_m, bin_m)
    idx = np.digitize(d_all, edges)
    x, y = [0.0], [0.0]
    for k in np.unique(idx):
        sel = idx == k
        if sel.sum() < 5 or d_all[sel].mean() <= 0:
            continue
        x.append(float(np.median(rel_all[sel])))
        y.append(float(np.median(d_all[sel])))
    order = np.argsort(y)
    x, y = np.maximum.accumulate(np.array(x)[order]), np.array(y)[order]
    keep = np.concatenate([[True], np.diff(x) > 1e-6])
    if keep.sum() < 3:
        raise ConfigError("calibration: the presses gave fewer than 3 distinct levels; use deeper presses")
    return DepthLUT(x[keep], y[keep], indenter_diameter_m, source)


def calibrate_from_dir(directory: str | Path, model: SensorModel | None = None) -> DepthLUT:
    """:func:`calibrate_lut` on an image set laid out as in the module docstring."""
    directory = Path(directory)
    manifest = directory / "presses.json"
    if not manifest.is_file():
        raise ConfigError(f"{directory}: no presses.json (the list of press images and their depths in mm)")
    try:
        data = json.loads(manifest.read_text())
        presses = data["presses"]
        diameter_m = float(data.get("indenter_diameter_mm", 2.0)) * 1e-3
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
        raise ConfigError(f"{manifest}: expected {{\"indenter_diameter_mm\": 2.0, \"presses\": "
                          f"[{{\"image\": ..., \"depth_mm\": ...}}]}} ({exc})") from None
    refs = sorted(directory.glob("reference*.png"))
    if not refs:
        raise ConfigError(f"{directory}: no reference*.png (unloaded frames)")
    pairs = []
    for k, p in enumerate(presses):
        try:
            name, depth_mm = p["image"], float(p["depth_mm"])
        except (KeyError, TypeError, ValueError):
            raise ConfigError(f"{manifest}: presses[{k}] needs 'image' and a numeric 'depth_mm', got {p!r}") from None
        pairs.append((_read_gray(directory / name), depth_mm * 1e-3))
    return calibrate_lut([_read_gray(p) for p in refs], pairs, diameter_m, model, source=str(directory))


def _read_gray(path: Path) -> np.ndarray:
    img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise ConfigError(f"{path}: cannot read the image (missing or not an image file)")
    return img


def write_calibration_set(renderer: SensorRenderer, directory: str | Path, depths_m: Sequence[float],
                          num_reference: int = 8, seed: int = 0) -> Path:
    """Render a calibration image set of 2 mm sphere presses (random centres on the cap) into ``directory``."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    for i in range(num_reference):
        cv2.imwrite(str(directory / f"reference_{i:02d}.png"), renderer.render().image)
    presses = []
    for i, d in enumerate(depths_m):
        press = Press.at(renderer.model, rng.uniform(0.0, 0.9), rng.uniform(-np.pi, np.pi), float(d), Indenter("sphere"))
        name = f"press_{i:03d}.png"
        cv2.imwrite(str(directory / name), renderer.render([press]).image)
        presses.append({"image": name, "depth_mm": round(float(d) * 1e3, 6)})
    (directory / "presses.json").write_text(json.dumps({"indenter_diameter_mm": 2.0, "presses": presses}, indent=1))
    return directory

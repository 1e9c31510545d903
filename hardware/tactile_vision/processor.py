"""The per-finger tactile image pipeline: frame -> :class:`~hardware.types.TactileReading`.

Steps for each frame (paper Appx. A.2; see the modules for the details):

1. :func:`~.frames.check_frame` - the frame is (480, 640) uint8 grayscale, or a clear error;
2. marker displacement against the reference frame - :class:`~.tracking.SparseLKTracker` (default) or
   :class:`~.tracking.FarnebackTracker` (``tracker="farneback"``, the paper's method);
3. validity - a marker counts only if the tracker kept it, it moved less than ``max_displacement_px``
   *and* it is still a bright spot on the current image (contrast against the inpainted background >= ``min_contrast_ratio`` of its reference
   contrast); markers missing from the reference segmentation stay invalid until the next reset;
4. depth - :class:`~.depth.DepthEstimator`: inpaint markers, relative brightness change, lookup table;
   G = the peak indentation, the per-marker indentation for the normal channel;
5. V - :func:`~.field.assemble_field` (same channels and normalisation as the simulator); the normal
   force from G through ``force_curve`` (the elastomer's calibrated force-indentation curve).

**Reference and drift.** :meth:`TactileProcessor.set_reference` takes one or several (averaged)
unloaded frames. With ``drift_rate > 0`` the reference follows slow changes (LED warm-up, elastomer
relaxation): after ``drift_every`` consecutive unloaded frames (no contact, every marker within
``drift_max_disp_px``), reference image and marker positions move ``drift_rate`` of the way to the
current ones.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from ..tactile_layout import NUM_MARKERS, TactileScales
from ..types import TactileReading
from .depth import DepthConfig, DepthEstimator, DepthLUT
from .field import assemble_field
from .frames import check_frame
from .segmentation import SegmentationConfig, match_to_layout, segment_markers
from .sensor_model import SensorModel
from .tracking import FarnebackConfig, FarnebackTracker, LKConfig, SparseLKTracker

DEFAULT_FORCE_CURVE = ((0.0, 0.0), (0.001, 1.2), (0.002, 5.0), (0.0027, 12.0), (0.0035, 25.0))
"""(indentation m, normal force N) points of the fingertip elastomer (the simulator's calibration)."""


@dataclass(frozen=True)
class ProcessorConfig:
    tracker: Literal["lk", "farneback"] = "lk"
    lk: LKConfig = field(default_factory=LKConfig)
    farneback: FarnebackConfig = field(default_factory=FarnebackConfig)
    segmentation: SegmentationConfig = field(default_factory=SegmentationConfig)
    depth: DepthConfig = field(default_factory=DepthConfig)
    scales: TactileScales = field(default_factory=TactileScales)
    contact_threshold_m: float = 1e-4
    """Minimum indentation G (m) for ``in_contact`` (the simulator's threshold)."""
    depth_deadband_m: float = 3e-5
    """Indentations below this (m) are reported as 0 (image noise)."""
    min_contrast_ratio: float = 0.25
    max_displacement_px: float = 25.0
    """A marker tracked farther than this from its reference (px; about twice the shear full scale) is
    taken as lost (it has locked onto something else), not reported."""
    force_curve: tuple[tuple[float, float], ...] = DEFAULT_FORCE_CURVE
    drift_rate: float = 0.0
    drift_every: int = 30
    drift_max_disp_px: float = 0.3

    def __post_init__(self) -> None:
        if self.tracker not in ("lk", "farneback"):
            raise ValueError(f"ProcessorConfig.tracker must be 'lk' or 'farneback', got {self.tracker!r}")
        if not 0 <= self.drift_rate <= 1:
            raise ValueError(f"ProcessorConfig.drift_rate must be in [0, 1], got {self.drift_rate}")
        d = np.array(self.force_curve, float)
        if d.ndim != 2 or d.shape[1] != 2 or np.any(np.diff(d[:, 0]) <= 0) or np.any(np.diff(d[:, 1]) < 0):
            raise ValueError("ProcessorConfig.force_curve must be (depth_m, force_n) pairs, both increasing")


@dataclass(frozen=True)
class ProcessedFrame:
    """A processed image: the reading plus the intermediate quantities (for viewers and tests).

    ``marker_px`` (33, 2) tracked marker pixels, ``displacement_px`` (33, 2) against the reference
    (0 where invalid), ``marker_indentation_m`` (33,), ``peak_px`` (2,) pixel of the deepest point."""

    reading: TactileReading
    marker_px: np.ndarray
    displacement_px: np.ndarray
    marker_indentation_m: np.ndarray
    peak_px: np.ndarray


class TactileProcessor:
    """Turns one fingertip camera's frames into readings; see the module docstring."""

    def __init__(self, lut: DepthLUT, config: ProcessorConfig | None = None, model: SensorModel | None = None):
        self.config = config or ProcessorConfig()
        self.model = model or SensorModel()
        c = self.config
        self.tracker = FarnebackTracker(c.farneback) if c.tracker == "farneback" else SparseLKTracker(c.lk)
        self.depth = DepthEstimator(self.model, lut, c.depth)
        self._force = np.array(c.force_curve, float)
        self._ref_img: np.ndarray | None = None
        self._ref_acc: np.ndarray | None = None
        self.reference_px: np.ndarray = self.model.marker_px.copy()
        self.reference_found = np.zeros(NUM_MARKERS, dtype=bool)
        self._ref_contrast = np.ones(NUM_MARKERS)
        self._min_contrast = self.config.min_contrast_ratio * self._ref_contrast
        self._unloaded = 0

    @property
    def has_reference(self) -> bool:
        return self._ref_img is not None

    def check(self, frame: object, where: str = "tactile frame") -> np.ndarray:
        c = self.model.config
        return check_frame(frame, c.width_px, c.height_px, where)

    def set_reference(self, frames: np.ndarray | Sequence[np.ndarray]) -> np.ndarray:
        """Unloaded frame(s) (averaged) as the zero of shear and indentation; returns the markers found (33,)."""
        if isinstance(frames, np.ndarray) and frames.ndim == 2:
            frames = [frames]
        imgs = [self.check(f, f"reference frame {i}") for i, f in enumerate(frames)]
        if not imgs:
            raise ValueError("set_reference: no frames given")
        acc = np.mean(np.stack(imgs).astype(np.float32), axis=0)
        blobs = segment_markers(np.rint(acc).astype(np.uint8), self.config.segmentation)
        pos, found = match_to_layout(blobs, self.model.marker_px, self.config.segmentation.match_radius_px)
        self.reference_px, self.reference_found = pos, found
        self._install_reference(acc)
        ref_bg = self.depth.reference_background
        self._ref_contrast = np.maximum(self._contrast(self._ref_shrunk, ref_bg, pos), 1.0)
        self._min_contrast = self.config.min_contrast_ratio * self._ref_contrast
        self._unloaded = 0
        return found.copy()

    def _install_reference(self, acc: np.ndarray) -> None:
        self._ref_acc = acc
        self._ref_img = np.rint(acc).astype(np.uint8)
        self.tracker.set_reference(self._ref_img, self.reference_px)
        self.depth.set_reference(self._ref_img, self.reference_px)
        self._ref_shrunk = self.depth.shrink(self._ref_img)

    def _contrast(self, shrunk: np.ndarray, background: np.ndarray, points_px: np.ndarray) -> np.ndarray:
        u, v = self.depth.image_to_map(points_px)
        return shrunk[v, u] - background[v, u]

    def process(self, frame: object) -> ProcessedFrame:
        """One frame -> :class:`ProcessedFrame` (raises BadFrameError on an unusable frame)."""
        if self._ref_img is None:
            raise RuntimeError("TactileProcessor: set_reference() before process()")
        img = self.check(frame)
        cfg = self.config
        pts, ok = self.tracker.track(img)
        disp = pts - self.reference_px
        ok &= self.reference_found
        ok &= np.einsum("ij,ij->i", disp, disp) <= cfg.max_displacement_px ** 2
        track_px = np.where(ok[:, None], pts, self.reference_px)
        q = self.depth.map_pixels(track_px)
        qu, qv = q[:, 0], q[:, 1]
        rel = self.depth.relative_difference(img, track_px, (qu, qv))
        # A tracked marker must still be visible: its contrast against the inpainted background.
        ok &= self._current_contrast((qu, qv)) >= self._min_contrast
        disp[~ok] = 0.0
        G, peak_px = self.depth.peak(rel)
        ind = self.depth.sample(rel, track_px, (qu, qv))
        ind[ind < cfg.depth_deadband_m] = 0.0
        if G < cfg.depth_deadband_m:
            G = 0.0
        V = assemble_field(self.model, disp, ind, ok, cfg.scales)
        in_contact = G >= cfg.contact_threshold_m
        contact = self.model.ray(peak_px[0], peak_px[1]) * self.model.config.radius_m if in_contact \
            else np.full(3, np.nan)
        force = float(np.interp(G, self._force[:, 0], self._force[:, 1]))
        reading = TactileReading(field=V, depth_m=float(G), normal_force_n=force, in_contact=bool(in_contact),
                                 contact_point=contact, marker_valid=ok)
        if cfg.drift_rate > 0:
            self._track_drift(img, in_contact, disp, ok)
        return ProcessedFrame(reading, track_px, disp, ind, peak_px)

    def _current_contrast(self, map_px: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
        """Marker brightness above the current background (the reference background times 1 + rel), at the
        markers' map pixels."""
        d = self.depth
        u, v = map_px
        bg = d.reference_background[v, u] * (1.0 + d.last_rel[v, u])
        return d.last_image[v, u] - bg

    def _track_drift(self, img: np.ndarray, in_contact: bool, disp: np.ndarray, ok: np.ndarray) -> None:
        cfg = self.config
        quiet = (not in_contact) and bool(np.all(np.abs(disp[ok]) <= cfg.drift_max_disp_px))
        self._unloaded = self._unloaded + 1 if quiet else 0
        if self._unloaded < cfg.drift_every:
            return
        self._unloaded = 0
        a = cfg.drift_rate
        self.reference_px = self.reference_px + a * disp
        self._install_reference((1.0 - a) * self._ref_acc + a * img.astype(np.float32))

"""Image processing of the vision-based tactile fingertips (paper Appx. A.1-A.2).

The core that a real sensor driver needs (:mod:`hardware.drivers.tactile_usb`), kept in ``hardware`` so
that drivers never import the application: the sensor model, frame checks, marker segmentation,
marker tracking (sparse Lucas-Kanade and Farneback), depth from the calibrated lookup table, the field
V, the per-finger :class:`TactileProcessor` and the banks that run the four side by side (threads: :class:`TactileBank`; processes:
:class:`ProcessTactileBank`). ``dexmove.tactile`` re-exports it and adds the
synthetic renderer, the calibration routine, the viewer and the benchmark.
"""

from .bank import DEFAULT_PARALLEL, Parallel, TactileBank, make_bank
from .depth import DepthConfig, DepthEstimator, DepthLUT, inpaint_normalized
from .field import assemble_field, image_to_tangent_shear
from .frames import BadFrameError, check_frame
from .process_bank import ProcessTactileBank
from .processor import ProcessedFrame, ProcessorConfig, TactileProcessor
from .segmentation import Blobs, SegmentationConfig, match_to_layout, segment_markers
from .sensor_model import SensorModel, SensorModelConfig
from .tracking import FarnebackConfig, FarnebackTracker, LKConfig, SparseLKTracker

__all__ = [
    "BadFrameError", "Blobs", "DEFAULT_PARALLEL", "DepthConfig", "DepthEstimator", "DepthLUT", "FarnebackConfig", "FarnebackTracker",
    "LKConfig", "Parallel", "ProcessTactileBank", "ProcessedFrame", "ProcessorConfig", "SegmentationConfig", "SensorModel", "SensorModelConfig",
    "SparseLKTracker", "TactileBank", "TactileProcessor", "assemble_field", "check_frame", "image_to_tangent_shear",
    "inpaint_normalized", "make_bank", "match_to_layout", "segment_markers",
]

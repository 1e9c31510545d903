"""Vision-based tactile sensing (paper Sec. 3.2, Appx. A.1-A.2) in the DexMove stack.

Re-exports the image-processing core of :mod:`hardware.tactile_vision` (which the USB sensor driver
uses) and adds the synthetic sensor renderer (:mod:`.renderer`), the depth-table calibration
(:mod:`.calibration`), the viewer overlay (:mod:`.viz`) and the benchmark (:mod:`.bench`).
"""

from hardware.tactile_vision import (
    BadFrameError,
    DepthLUT,
    ProcessedFrame,
    ProcessorConfig,
    SensorModel,
    SensorModelConfig,
    TactileProcessor,
)

from .calibration import calibrate_from_dir, calibrate_lut, write_calibration_set
from .renderer import Indenter, Press, RenderConfig, RenderedFrame, SensorRenderer

__all__ = [
    "BadFrameError", "DepthLUT", "Indenter", "Press", "ProcessedFrame", "ProcessorConfig", "RenderConfig",
    "RenderedFrame", "SensorModel", "SensorModelConfig", "SensorRenderer", "TactileProcessor",
    "calibrate_from_dir", "calibrate_lut", "write_calibration_set",
]

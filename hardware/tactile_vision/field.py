"""Assembly of the tactile vector field V (33, 4) from processed images, in the simulator's convention.

Channels and normalisation are those of :func:`hardware.tactile_layout.encode_field` (the simulated
sensor uses the same function): shear direction (2, unit, in each marker's (e1, e2) tangent basis),
shear magnitude (pole pixels / ``TactileScales.shear_displacement_scale_px``, clipped to [0, 1]) and
normal (indentation / ``depth_scale_m``, clipped to [0, 1]). Markers that are not tracked get a zero row
and ``marker_valid`` False, as the simulator's dropout does.
"""

from __future__ import annotations

import numpy as np

from ..tactile_layout import NUM_MARKERS, TactileScales, encode_field
from .sensor_model import SensorModel


def image_to_tangent_shear(model: SensorModel, displacement_px: np.ndarray) -> np.ndarray:
    """Marker image displacements (33, 2) px -> tangential shear (33, 2) in pole pixels, (e1, e2) basis."""
    return np.einsum("kij,kj->ki", model.image_to_tangent_pole_px, np.asarray(displacement_px, float))


def assemble_field(model: SensorModel, displacement_px: np.ndarray, indentation_m: np.ndarray,
                   valid: np.ndarray, scales: TactileScales) -> np.ndarray:
    """V (33, 4) from image displacements (33, 2) px, marker indentations (33,) m and validity (33,) bool."""
    shear = image_to_tangent_shear(model, displacement_px)
    valid = np.asarray(valid, dtype=bool).reshape(NUM_MARKERS)
    shear[~valid] = 0.0
    ind = np.where(valid, indentation_m, 0.0)
    V = encode_field(shear, scales.shear_displacement_scale_px, ind, scales)
    V[~valid] = 0.0
    return V

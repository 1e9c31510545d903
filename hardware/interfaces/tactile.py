"""Per-finger vision-based tactile sensing: the tactile vector field V and the indentation G."""

from __future__ import annotations

import abc

from ..tactile_layout import TactileScales
from ..types import TactileFrame
from .base import Sensor


class TactileSensor(Sensor):
    """Four fingertip sensors read together (finger order index, middle, ring, thumb).

    Each :class:`~hardware.types.TactileReading` holds V (33, 4) normalised with :attr:`scales`
    (documented in :class:`~hardware.tactile_layout.TactileScales`), the indentation depth G (m) and
    the contact point C in the fingertip frame.
    """

    def __init__(self, name: str, scales: TactileScales | None = None, stale_after_s: float = 0.1):
        super().__init__(name, stale_after_s)
        self.scales = scales or TactileScales()

    @abc.abstractmethod
    def read(self) -> TactileFrame:
        """Newest frame for all fingers; raises StaleSensorError if older than the watchdog allows."""

    @abc.abstractmethod
    def reset_reference(self) -> None:
        """Take the current (unloaded) state as the zero of shear and indentation."""

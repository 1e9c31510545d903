"""Device lifecycle shared by every hardware interface.

A device is created disconnected; :meth:`Device.connect` opens it, :meth:`Device.close` releases it
(idempotent), and it can be used as a context manager. Schema properties (names, limits, shapes) are
readable while disconnected; reads and commands raise :class:`~hardware.errors.NotConnectedError`.

Every actuated device has a **stop path**: :meth:`Actuator.stop` halts motion at once and latches;
commands are refused with :class:`~hardware.errors.SafetyError` until :meth:`Actuator.clear_stop`.
Every sensor has a **stale-data watchdog**: :meth:`Sensor.check_fresh` raises
:class:`~hardware.errors.StaleSensorError` when the newest observation is older than
``stale_after_s`` on the device's clock.
"""

from __future__ import annotations

import abc
from typing import Self

from ..errors import NotConnectedError, SafetyError, StaleSensorError


class Clock(abc.ABC):
    """Time source the control loops run on.

    On hardware it is the wall clock and :meth:`sleep` waits; in the simulator it is simulated time
    and :meth:`sleep` advances the physics, so the same 30 Hz loop runs in both.
    """

    @abc.abstractmethod
    def now(self) -> float:
        """Current time (s)."""

    @abc.abstractmethod
    def sleep(self, duration_s: float) -> None:
        """Let ``duration_s`` seconds pass (real or simulated)."""

    def sleep_until(self, t_s: float) -> None:
        dt = t_s - self.now()
        if dt > 0:
            self.sleep(dt)


class Device:
    """Base of every device: a name, a lifecycle and a context manager."""

    def __init__(self, name: str):
        self.name = name
        self._connected = False

    @property
    def is_connected(self) -> bool:
        return self._connected

    def connect(self) -> None:
        """Open the device (idempotent)."""
        if not self._connected:
            self._connect()
            self._connected = True

    def close(self) -> None:
        """Release the device (idempotent). Actuators stop before they let go."""
        if self._connected:
            try:
                self._close()
            finally:
                self._connected = False

    def _connect(self) -> None:  # noqa: B027 - optional hook
        """Device-specific opening."""

    def _close(self) -> None:  # noqa: B027 - optional hook
        """Device-specific release."""

    def require_connected(self) -> None:
        if not self._connected:
            raise NotConnectedError(f"{type(self).__name__} {self.name!r} is not connected; call connect() first")

    def __enter__(self) -> Self:
        self.connect()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "connected" if self._connected else "disconnected"
        return f"<{type(self).__name__} {self.name!r} {state}>"


class Sensor(Device):
    """A device that produces timestamped observations, watched for staleness."""

    def __init__(self, name: str, stale_after_s: float):
        super().__init__(name)
        if stale_after_s <= 0:
            raise ValueError(f"stale_after_s must be > 0, got {stale_after_s}")
        self.stale_after_s = float(stale_after_s)

    def check_fresh(self, stamp_s: float, now_s: float) -> None:
        """Raise :class:`StaleSensorError` if an observation stamped ``stamp_s`` is too old at ``now_s``."""
        age = now_s - stamp_s
        if age > self.stale_after_s:
            raise StaleSensorError(
                f"{type(self).__name__} {self.name!r}: newest data is {age * 1e3:.0f} ms old "
                f"(watchdog limit {self.stale_after_s * 1e3:.0f} ms)"
            )


class Actuator(Device):
    """A device that moves; owns the latched stop."""

    def __init__(self, name: str):
        super().__init__(name)
        self._stopped = False
        self._stop_reason = ""

    @property
    def stopped(self) -> bool:
        return self._stopped

    def stop(self, reason: str = "stop requested") -> None:
        """Halt at once (hold the measured position) and refuse commands until :meth:`clear_stop`."""
        self._stopped = True
        self._stop_reason = reason
        if self._connected:
            self._halt()

    def clear_stop(self) -> None:
        self._stopped = False
        self._stop_reason = ""

    def require_ready(self) -> None:
        """Connected and not stopped, or raise."""
        self.require_connected()
        if self._stopped:
            raise SafetyError(
                f"{type(self).__name__} {self.name!r} is stopped ({self._stop_reason}); "
                "call clear_stop() before commanding it"
            )

    @abc.abstractmethod
    def _halt(self) -> None:
        """Device-specific immediate stop: hold the current measured position."""

    def close(self) -> None:
        if self._connected:
            try:
                self._halt()
            finally:
                super().close()

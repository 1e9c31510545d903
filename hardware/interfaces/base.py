"""Device lifecycle shared by every hardware interface.

A device is created disconnected; :meth:`Device.connect` opens it, :meth:`Device.close` releases it
(idempotent), and it can be used as a context manager. Schema properties (names, limits, shapes) are
readable while disconnected; reads and commands raise :class:`~hardware.errors.NotConnectedError`.

Every actuated device has a **stop path**: :meth:`Actuator.stop` halts motion at once and latches;
commands are refused with :class:`~hardware.errors.SafetyError` until :meth:`Actuator.clear_stop`.
Every sensor has a **stale-data watchdog**: :meth:`Sensor.check_fresh` raises
:class:`~hardware.errors.StaleSensorError` when the newest observation is older than
``stale_after_s`` on the device's clock - or when its stamp cannot be trusted: not a finite number,
or newer than the clock by more than :data:`FUTURE_STAMP_TOLERANCE_S` (a wrong clock or a corrupt
frame; data from the future is not fresh). :func:`stamp_problem` is the one rule, shared with the
safety layer's monitor.
"""

from __future__ import annotations

import abc
import logging
import math
from typing import Any, Self

from ..errors import NotConnectedError, SafetyError, StaleSensorError

logger = logging.getLogger(__name__)

FUTURE_STAMP_TOLERANCE_S = 0.05
"""How far (s) a stamp may lie ahead of the clock and still count as fresh: clocks of one machine
agree to well under a millisecond; 50 ms covers a device clock synchronised over the network."""


def stamp_problem(stamp_s: Any, now_s: float, stale_after_s: float) -> str | None:
    """Why data stamped ``stamp_s`` is not fresh at ``now_s`` (both s, one clock), or None when it is.

    Stale: older than ``stale_after_s``, not a finite number, or more than :data:`FUTURE_STAMP_TOLERANCE_S`
    in the future."""
    try:
        stamp, now = float(stamp_s), float(now_s)
    except (TypeError, ValueError):
        return f"data has no usable time stamp ({stamp_s!r})"
    if not math.isfinite(stamp):
        return f"data has no valid time stamp ({stamp})"
    if not math.isfinite(now):
        return f"data cannot be dated: the clock reads {now}"
    age = now - stamp
    if age < -FUTURE_STAMP_TOLERANCE_S:
        return (f"data is stamped {-age * 1e3:.0f} ms in the future (tolerance {FUTURE_STAMP_TOLERANCE_S * 1e3:.0f} "
                "ms): a wrong clock or a corrupt stamp")
    if age > stale_after_s:
        return f"data is {age * 1e3:.0f} ms old (watchdog limit {stale_after_s * 1e3:.0f} ms)"
    return None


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
            logger.debug("%s %r connected", type(self).__name__, self.name)

    def close(self) -> None:
        """Release the device (idempotent). Actuators stop before they let go."""
        if self._connected:
            try:
                self._close()
            finally:
                self._connected = False
                logger.debug("%s %r closed", type(self).__name__, self.name)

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
        if not 0 < stale_after_s < math.inf:
            raise ValueError(f"stale_after_s must be > 0 and finite, got {stale_after_s}")
        self.stale_after_s = float(stale_after_s)

    def check_fresh(self, stamp_s: float, now_s: float) -> None:
        """Raise :class:`StaleSensorError` unless an observation stamped ``stamp_s`` is fresh at ``now_s``
        (see :func:`stamp_problem`)."""
        problem = stamp_problem(stamp_s, now_s, self.stale_after_s)
        if problem is not None:
            raise StaleSensorError(f"{type(self).__name__} {self.name!r}: newest {problem}")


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
        if not self._stopped:
            logger.warning("%s %r stopped: %s", type(self).__name__, self.name, reason)
        self._stopped = True
        self._stop_reason = reason
        if self._connected:
            self._halt()

    def clear_stop(self) -> None:
        if self._stopped:
            logger.info("%s %r: stop cleared", type(self).__name__, self.name)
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

"""Error hierarchy shared by every DexMove layer.

One root, :class:`DexMoveError`; each layer subclasses it so callers can catch broadly or narrowly.
Messages say what was wrong, where it came from (file, line, field) and what is allowed.
"""

from __future__ import annotations


class DexMoveError(Exception):
    """Root of every error DexMove raises on purpose."""


class ConfigError(DexMoveError, ValueError):
    """A configuration value (scene file, rig config, CLI option) is invalid."""


def check_choice(value: object, choices: tuple[str, ...] | list[str], where: str) -> None:
    """ConfigError naming ``where`` and the ``choices`` unless ``value`` is one of them."""
    if value not in choices:
        raise ConfigError(f"{where} must be one of {list(choices)}, got {value!r}")


class SceneError(ConfigError):
    """A scene file could not be loaded or is invalid.

    ``problems`` lists one human-readable line per problem, each naming the file, the field path,
    the YAML line where known, and what was expected.
    """

    def __init__(self, path: str, problems: list[str]):
        self.path = path
        self.problems = list(problems)
        header = f"invalid scene file {path}: {len(self.problems)} problem(s)"
        super().__init__("\n  - ".join([header, *self.problems]))

    def __reduce__(self):  # rebuilt from its own arguments when it crosses a process boundary
        return (type(self), (self.path, self.problems))


class DeviceError(DexMoveError, RuntimeError):
    """A device failed or was used outside its lifecycle (e.g. read before ``connect``)."""


class NotConnectedError(DeviceError):
    """The device was used before :meth:`connect` or after :meth:`close`."""


class ObjectNotVisibleError(DeviceError):
    """The cameras see too little of an object to perceive it (hidden by the hand, another object, or out
    of view): looking again from elsewhere may help; nothing is wrong with the devices."""


class SafetyError(DeviceError):
    """A command was rejected by a safety check (workspace, limits, stale sensors, stop latched).

    The device did not move."""


class StaleSensorError(SafetyError):
    """A sensor's newest observation is older than its watchdog allows."""


class RegistryError(DexMoveError, KeyError):
    """An unknown name was looked up in a registry; the message lists what exists."""

    def __str__(self) -> str:  # KeyError quotes its argument; keep the message readable
        return str(self.args[0]) if self.args else ""

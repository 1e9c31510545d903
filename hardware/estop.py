"""The emergency-stop latch file: how ``dexmove hw stop`` stops rigs running in other processes.

The latch is a small JSON file in a format no other file has::

    {"dexmove_estop": 1, "reason": "person in the workspace", "time": 1718000000.0, "pid": 4242, "host": "lab1"}

* :func:`trigger_estop` writes it atomically (a temporary file in the same folder, then ``os.replace``;
  the temporary file is removed on every failure path). It replaces an existing file only when that
  file is a latch: a config pointing the latch at ``/etc/passwd`` (or at a directory, a link, a device)
  is refused with :class:`EstopFileError` and nothing there is touched.
* :func:`clear_estop` removes the file only when it is a latch.
* :func:`read_estop` is what every :class:`~hardware.safety.SafetyMonitor` poll calls. It is
  fail-safe: a file that is not a latch (unreadable, foreign content, a directory) counts as *set*.
  It never blocks (a FIFO at the path is not opened for reading in blocking mode).
* :func:`emergency_stop` is the command's whole job and never depends on one write succeeding: when
  the requested latch cannot be written it sets :data:`MACHINE_ESTOP_FILE`, the machine-wide latch
  every hardware rig watches besides its own, and reports both.
"""

from __future__ import annotations

import errno
import json
import math
import os
import socket
import stat
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from .errors import ConfigError

__all__ = [
    "LATCH_KEY",
    "LATCH_VERSION",
    "MACHINE_ESTOP_FILE",
    "MAX_LATCH_BYTES",
    "EstopFileError",
    "StopOutcome",
    "clear_estop",
    "emergency_stop",
    "inspect_latch",
    "read_estop",
    "trigger_estop",
]

LATCH_KEY = "dexmove_estop"
"""The key that marks a file as a DexMove e-stop latch; its value is the format version."""
LATCH_VERSION = 1
MACHINE_ESTOP_FILE = Path(tempfile.gettempdir()) / "dexmove-estop.json"
"""The machine-wide latch (the default ``safety.estop_file``); every hardware rig watches it."""
MAX_LATCH_BYTES = 4096
"""A latch is a few hundred bytes; a bigger file is not one (and is not read whole)."""
MAX_REASON_CHARS = 500

LatchKind = Literal["absent", "latch", "other"]
_LEGACY_KEYS = {"reason", "time", "pid"}  # latches written before the format had its marker key


class EstopFileError(ConfigError):
    """The latch path cannot hold the latch (it is another kind of file, a directory, unwritable)."""

    def __init__(self, path: Path, message: str):
        self.path = Path(path)
        super().__init__(f"e-stop latch {path}: {message}")


def _read_head(path: Path) -> tuple[bytes | None, str]:
    """The first bytes of the regular file at ``path`` (None and why, for anything else)."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOFOLLOW", 0))
    except FileNotFoundError:
        return None, "absent"
    except ValueError:  # an embedded NUL character
        return None, "is not a valid path"
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            return None, "is a symbolic link, not a latch file"
        if exc.errno == errno.EISDIR:
            return None, "is a directory, not a latch file"
        if exc.errno == errno.ENOTDIR:
            return None, "absent"
        return None, f"cannot be read ({exc.strerror or exc})"
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            return None, "is a directory, not a latch file"
        if not stat.S_ISREG(st.st_mode):
            return None, "is not a regular file (a device, pipe or socket), not a latch file"
        return os.read(fd, MAX_LATCH_BYTES + 1), ""
    except OSError as exc:
        return None, f"cannot be read ({exc.strerror or exc})"
    finally:
        os.close(fd)


def _latch_record(raw: bytes) -> dict[str, Any] | None:
    """The latch's fields when ``raw`` is a latch, else None."""
    if len(raw) > MAX_LATCH_BYTES:
        return None
    try:
        value = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        return None
    if not isinstance(value, dict):
        return None
    if value.get(LATCH_KEY) == LATCH_VERSION or set(value) == _LEGACY_KEYS:
        if isinstance(value.get("reason"), str):
            return value
    return None


def inspect_latch(path: str | Path) -> tuple[LatchKind, dict[str, Any] | str]:
    """``("absent", "")``, ``("latch", fields)`` or ``("other", why it is not a latch)``."""
    raw, why = _read_head(Path(path))
    if raw is None:
        return ("absent", "") if why == "absent" else ("other", why)
    record = _latch_record(raw)
    if record is None:
        return "other", "holds something else than an e-stop latch (no \"dexmove_estop\" marker)"
    return "latch", record


def read_estop(path: str | Path) -> dict[str, Any] | None:
    """The latch's contents (reason, time, pid) or None when nothing is at ``path``.

    Fail-safe: anything else at the path counts as a set latch, with a reason saying what it is."""
    kind, info = inspect_latch(path)
    if kind == "absent":
        return None
    if kind == "latch":
        assert isinstance(info, dict)
        return info
    return {"reason": f"{path} {info}; treated as an emergency stop", "time": None, "pid": None}


def trigger_estop(path: str | Path, reason: str = "emergency stop") -> Path:
    """Write the latch at ``path`` atomically; every :class:`~hardware.safety.SafetyMonitor` watching it stops.

    Raises :class:`EstopFileError` (nothing written, no temporary file left) when ``path`` holds
    anything but a latch, or its folder cannot hold the file."""
    path = Path(path).expanduser()
    kind, info = inspect_latch(path)
    if kind == "other":
        raise EstopFileError(path, f"{info}; refusing to overwrite it (point the latch at a file of its own)")
    text = str(reason)[:MAX_REASON_CHARS]
    now = time.time()
    try:
        host = socket.gethostname()
    except OSError:
        host = ""
    body = json.dumps({LATCH_KEY: LATCH_VERSION, "reason": text, "time": now if math.isfinite(now) else None,
                       "pid": os.getpid(), "host": host})
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:
        raise EstopFileError(path, f"its folder cannot hold the latch ({exc.strerror or exc})") from None
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(body)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError):
            raise EstopFileError(path, f"cannot be written ({exc.strerror or exc})") from None
        raise
    return path


def clear_estop(path: str | Path) -> bool:
    """Remove the latch; True if it was set. Stopped rigs still need ``clear_stop()``.

    Raises :class:`EstopFileError` and removes nothing when ``path`` holds anything but a latch."""
    path = Path(path).expanduser()
    kind, info = inspect_latch(path)
    if kind == "absent":
        return False
    if kind == "other":
        raise EstopFileError(path, f"{info}; not removed (only a latch written by `dexmove hw stop` is)")
    try:
        path.unlink()
    except FileNotFoundError:
        return False
    except OSError as exc:
        raise EstopFileError(path, f"cannot be removed ({exc.strerror or exc})") from None
    return True


@dataclass(frozen=True)
class StopOutcome:
    """What :func:`emergency_stop` did: the latch it set (None: none could be set) and the errors on the way."""

    set_at: Path | None
    errors: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        return self.set_at is not None and not self.errors


_MACHINE = object()


def emergency_stop(path: Path | None, reason: str, fallback: Path | None | object = _MACHINE,
                   problem: str | None = None) -> StopOutcome:
    """Set the latch at ``path``; when that fails (or ``path`` is None because ``problem`` kept it from being
    known), set ``fallback`` instead (default: :data:`MACHINE_ESTOP_FILE`; None: no fallback). Never raises
    for a file problem; the outcome lists what went wrong."""
    if fallback is _MACHINE:
        fallback = MACHINE_ESTOP_FILE
    errors = [problem] if problem else []
    tried: list[Path] = []
    for target in (path, fallback):
        if not isinstance(target, str | Path) or Path(target) in tried:
            continue
        tried.append(Path(target))
        try:
            return StopOutcome(trigger_estop(target, reason), tuple(errors))
        except EstopFileError as exc:
            errors.append(str(exc))
        except Exception as exc:  # noqa: BLE001 - whatever breaks one latch, the fallback is still tried
            errors.append(f"e-stop latch {target}: setting it failed ({type(exc).__name__}: {exc})")
    return StopOutcome(None, tuple(errors))

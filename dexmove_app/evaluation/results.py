"""The resumable results file of an evaluation: JSON Lines, one finished trial per line.

Line 1 is a header ``{"kind": "header", "config": {...}}`` naming what is evaluated (method, scene, seed,
trial generation...); every further line is ``{"kind": "trial", ...}``, written and flushed as soon as
the trial finishes, so an interrupted run loses at most the trials in progress. Re-running with the same
file resumes: finished trials are read back and skipped. A torn last line (the process died while
writing it) is dropped. A file written for another configuration is refused with the fields that differ.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from hardware.errors import ConfigError

__all__ = ["ResultsFile"]


class ResultsFile:
    """Append-only JSONL store of finished trials keyed by ``record["key"]``."""

    def __init__(self, path: Path, config: dict[str, Any], done: dict[str, dict[str, Any]]):
        self.path = path
        self.config = config
        self.done = done

    @classmethod
    def open(cls, path: str | Path, config: dict[str, Any]) -> ResultsFile:
        """Open (resume) or create ``path`` for ``config`` (a JSON-ready dict)."""
        path = Path(path)
        config = json.loads(json.dumps(config))  # normalised: tuples -> lists
        done: dict[str, dict[str, Any]] = {}
        if path.exists() and path.stat().st_size > 0:
            raw = path.read_bytes()
            complete = raw[: raw.rfind(b"\n") + 1]
            if len(complete) != len(raw):  # torn last line: cut it off before appending
                with path.open("r+b") as f:
                    f.truncate(len(complete))
            lines = complete.decode("utf-8").splitlines()
            if not lines:
                raise ConfigError(f"results file {path}: no complete header line; delete it or pick another --out")
            try:
                header = json.loads(lines[0])
            except json.JSONDecodeError as e:
                raise ConfigError(f"results file {path}, line 1: not JSON ({e}); delete it or pick another --out") from None
            if header.get("kind") != "header" or "config" not in header:
                raise ConfigError(f"results file {path}, line 1: expected a header {{'kind': 'header', 'config': ...}}")
            old = header["config"]
            diff = sorted(k for k in set(old) | set(config) if old.get(k) != config.get(k))
            if diff:
                details = "; ".join(f"{k}: file {old.get(k)!r}, now {config.get(k)!r}" for k in diff)
                raise ConfigError(f"results file {path} was written for another evaluation ({details}); "
                                  "use the same options to resume, or another --out")
            for n, line in enumerate(lines[1:], start=2):
                try:
                    rec = json.loads(line)
                except json.JSONDecodeError as e:
                    raise ConfigError(f"results file {path}, line {n}: not JSON ({e})") from None
                if rec.pop("kind", None) == "trial" and "key" in rec:
                    done[rec["key"]] = rec
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            with path.open("w", encoding="utf-8") as f:
                f.write(json.dumps({"kind": "header", "config": config}) + "\n")
                f.flush()
                os.fsync(f.fileno())
        return cls(path, config, done)

    def append(self, record: dict[str, Any]) -> None:
        """Write one finished trial (must carry ``key``) and flush it to disk."""
        with self.path.open("a", encoding="utf-8") as f:
            f.write(json.dumps({"kind": "trial", **record}, allow_nan=False) + "\n")
            f.flush()
            os.fsync(f.fileno())
        self.done[record["key"]] = dict(record)

"""Seeded mutations of valid inputs for the fuzz tests: hostile numbers, dropped and repeated keys, nested
values, aliases and small text corruptions. Every generator is deterministic for a given ``random.Random``."""

from __future__ import annotations

import copy
import math
import random
import time
from collections.abc import Callable, Iterator
from typing import Any

import yaml

HOSTILE_VALUES: list[Any] = [
    math.nan, math.inf, -math.inf, 1e308, -1e308, 1e-300, -1.0, 0, -0.0, 10**50, 10**400, "0.6", "nan", True, False,
    None, "", " ", [], {}, [1, 2], {"a": 1}, "x" * 300, 3.5, -7, 1e20,
]
"""What a number (or any value) may be replaced by."""

MAX_SECONDS = 2.0
"""Hang guard: every case must be answered within this (generous) time."""


def paths(data: Any, prefix: tuple = ()) -> Iterator[tuple]:
    """Every path (keys and indices) into ``data``, parents before children."""
    yield prefix
    if isinstance(data, dict):
        for k, v in data.items():
            yield from paths(v, (*prefix, k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            yield from paths(v, (*prefix, i))


def _get(data: Any, path: tuple) -> Any:
    for p in path:
        data = data[p]
    return data


def _set(data: Any, path: tuple, value: Any) -> Any:
    if not path:
        return value
    _get(data, path[:-1])[path[-1]] = value
    return data


def mutate_data(data: Any, rng: random.Random) -> Any:
    """One structural mutation of a deep copy of ``data``."""
    data = copy.deepcopy(data)
    every = list(paths(data))
    numbers = [p for p in every if p and isinstance(_get(data, p), int | float) and not isinstance(_get(data, p), bool)]
    keyed = [p for p in every if p and isinstance(_get(data, p[:-1]), dict)]
    kind = rng.choice(["number", "number", "number", "value", "drop", "nest", "swap_type"])
    if kind == "number" and numbers:
        return _set(data, rng.choice(numbers), rng.choice(HOSTILE_VALUES))
    if kind == "drop" and keyed:
        p = rng.choice(keyed)
        del _get(data, p[:-1])[p[-1]]
        return data
    target = rng.choice(every[1:] or every)
    if kind == "nest":
        return _set(data, target, rng.choice([[_get(data, target)], {"x": _get(data, target)}]))
    if kind == "swap_type":
        return _set(data, target, str(_get(data, target)))
    return _set(data, target, rng.choice(HOSTILE_VALUES))


def mutate_text(text: str, rng: random.Random) -> str:
    """One text-level mutation: a repeated key, an alias, an alias bomb, a corrupted or deleted character."""
    lines = text.splitlines()
    kind = rng.choice(["duplicate", "alias", "bomb", "delete", "insert", "truncate"])
    keyed = [i for i, line in enumerate(lines) if ":" in line and not line.lstrip().startswith("#")]
    if kind == "duplicate" and keyed:
        i = rng.choice(keyed)
        lines.insert(i + 1, lines[i])
        return "\n".join(lines) + "\n"
    if kind == "alias" and len(keyed) > 1:
        i, j = sorted(rng.sample(keyed, 2))
        key_i, _, val_i = lines[i].partition(":")
        key_j, _, _ = lines[j].partition(":")
        if val_i.strip():
            lines[i] = f"{key_i}: &anchor{val_i}"
            lines[j] = f"{key_j}: *anchor"
        return "\n".join(lines) + "\n"
    if kind == "bomb":
        levels = "".join(f"z{k}: &z{k} [" + ",".join([f"*z{k - 1}"] * 9 if k else ['"lol"'] * 9) + "]\n"
                         for k in range(9))
        return levels + text
    if kind == "delete" and text:
        i = rng.randrange(len(text))
        return text[:i] + text[i + 1:]
    if kind == "insert" and text:
        i = rng.randrange(len(text))
        return text[:i] + rng.choice([":", "[", "{", "&a", "*a", "\t", "- ", "'", '"', "!!python/none ", "\x00"]) + text[i:]
    return text[: rng.randrange(len(text) + 1)]


def mutants(base_text: str, n: int, seed: int) -> Iterator[tuple[int, str]]:
    """``n`` seeded mutants of ``base_text``: structural ones (through the data) and text-level ones."""
    rng = random.Random(seed)
    data = yaml.safe_load(base_text)
    for i in range(n):
        if rng.random() < 0.6:
            mutated = data
            for _ in range(rng.choice([1, 1, 2, 3])):
                mutated = mutate_data(mutated, rng)
            yield i, yaml.safe_dump(mutated, sort_keys=False, allow_unicode=True)
        else:
            yield i, mutate_text(base_text, rng)


def timed(fn: Callable[[], Any]) -> tuple[Any, Exception | None, float]:
    """``(result, exception, seconds)`` of ``fn()``; an exception is returned, not raised."""
    t0 = time.perf_counter()
    try:
        result, error = fn(), None
    except Exception as exc:  # noqa: BLE001 - the test decides which ones are allowed
        result, error = None, exc
    return result, error, time.perf_counter() - t0

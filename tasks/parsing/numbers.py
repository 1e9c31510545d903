"""Numbers in language commands: read whole, in their unit, and refused when they cannot be meant.

A number in a command is a distance ("10 cm", "0.1 m", "15 mm", "10,5 cm", "1e-1 m"), an angle
("45 degrees", "45°", "1.57 rad") or a count ("region 2"). The offline parser used to read the digits it
recognised and drop the rest, so "-10 cm" lost its sign, "1000 km" and "nan cm" became the default
10 cm and "1e20 degrees" became 20 degrees - and the robot moved. Here a number is read whole:

* sign (``-10 cm``, ``minus 10 cm``), decimal point or decimal comma (``10,5`` = 10.5; ``1,500`` is
  ambiguous - a thousands separator or a decimal comma - and refused), exponent (``1e-2 m``), the unit
  in any case (``10 CM``, ``10cm``, ``metres``, ``°``, ``rad``);
* every literal must be a finite number of at most :data:`MAX_NUMBER_CHARS` characters; ``nan``,
  ``inf`` and ``infinity`` are refused wherever a number could stand;
* a distance must be within :func:`max_distance_m` (the table's diagonal: no move on the table is
  longer) and an angle within :data:`MAX_TURN_DEG` (one turn);
* a unit the parser does not take (km, ft, ...) and a unit word without a number in digits ("a
  hundred cm") are refused rather than ignored; so are digits in other scripts, fractions (``1/2``,
  ``½``) and ranges (``10-20 cm``).

Refusals are :class:`NumberError` (a ConfigError: the CLI exits 2), quoting the number as written;
nothing moves, because parsing ends before any motion starts.
"""

from __future__ import annotations

import math
import re
import unicodedata

from hardware.errors import ConfigError

__all__ = [
    "ANGLE_UNITS",
    "DISTANCE_UNITS",
    "MAX_NUMBER_CHARS",
    "MAX_TURN_DEG",
    "NumberError",
    "UNSUPPORTED_UNITS",
    "check_distance",
    "check_quantities",
    "check_turn",
    "max_distance_m",
    "prepare",
    "quote",
]

MAX_TURN_DEG = 360.0
"""Largest rotation (absolute or relative) a command may ask for, degrees: one full turn."""
MAX_NUMBER_CHARS = 32
"""Longest number literal (characters, sign included): no distance or angle needs more digits."""

DISTANCE_UNITS: dict[str, float] = {
    "mm": 0.001, "mms": 0.001, "millimeter": 0.001, "millimeters": 0.001, "millimetre": 0.001, "millimetres": 0.001,
    "cm": 0.01, "cms": 0.01, "centimeter": 0.01, "centimeters": 0.01, "centimetre": 0.01, "centimetres": 0.01,
    "m": 1.0, "meter": 1.0, "meters": 1.0, "metre": 1.0, "metres": 1.0, "inch": 0.0254, "inches": 0.0254,
}
"""Distance unit -> metres."""
ANGLE_UNITS: dict[str, float] = {
    "deg": 1.0, "degs": 1.0, "degree": 1.0, "degrees": 1.0,
    "rad": math.degrees(1.0), "rads": math.degrees(1.0), "radian": math.degrees(1.0), "radians": math.degrees(1.0),
}
"""Angle unit -> degrees."""
UNSUPPORTED_UNITS = frozenset({
    "km", "kms", "kilometer", "kilometers", "kilometre", "kilometres", "dm", "decimeter", "decimeters", "decimetre",
    "decimetres", "um", "micrometer", "micrometers", "micrometre", "micrometres", "micron", "microns", "nm",
    "nanometer", "nanometers", "nanometre", "nanometres", "ft", "foot", "feet", "yd", "yard", "yards", "mi", "mile",
    "miles", "grad", "grads", "gradian", "gradians", "gon", "turns", "revolution", "revolutions", "rev", "revs",
})
"""Units that mean a length or an angle but that commands do not take: refused, never ignored."""
ORDINAL_SUFFIXES = frozenset({"st", "nd", "rd", "th"})

NUMBER_WORDS = frozenset({"zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten",
                          "twelve", "fifteen", "twenty", "thirty", "forty", "forty-five", "fifty", "sixty", "ninety",
                          "a", "an", "half", "quarter"})
"""Words the offline parser reads as numbers before a unit ("ten cm", "a quarter turn")."""
NOT_FINITE_WORDS = frozenset({"nan", "inf", "infinity", "infinite"})

_LITERAL = re.compile(r"(?:(?<=[xy])|(?<![a-z0-9_.]))(?P<lit>[-+]?(?:\d[\d.]*|\.\d[\d.]*)(?:e[-+]?\d+)?)(?P<tail>[a-z]*)")
"""A number as written (digits and points, sign, exponent) and the letters stuck to it; ``x0.1`` counts."""
_VALID = re.compile(r"[-+]?(?:\d+(?:\.\d+)?|\.\d+)(?:e[-+]?\d+)?")


class NumberError(ConfigError):
    """A number in a command that cannot be meant (not finite, too large, ambiguous, in an unknown unit)."""


def quote(literal: str) -> str:
    """``literal`` for a message: as written, shortened when it is very long."""
    if len(literal) <= 40:
        return repr(literal)
    return repr(literal[:20] + "...") + f" ({len(literal)} characters)"


def max_distance_m(table_size_m: tuple[float, float]) -> float:
    """Longest displacement a command may ask for on this table: its diagonal (m)."""
    return float(math.hypot(*table_size_m))


# ---------------------------------------------------------------------- before normalisation
_DECIMAL_COMMA = re.compile(r"(?<![\d.,])([-+]?\d+),(\d+)(?![\d.,])")
_FRACTION = re.compile(r"\d\s*/\s*\d")
_RANGE = re.compile(r"(?<![e\d.])\d+(?:\.\d+)?(?:[-+]|\s+to\s+(?=\d[\d.]*\s*(?:mm|cm|m|deg|degrees?)\b))\d[\d.]*", re.I)
_SIGN_WORD = re.compile(r"\b(minus|negative|plus)\s+(?=[\d.])", re.IGNORECASE)
_LONE_SIGN = re.compile(r"(?<![\w.])([-+])\s+(?=\d)")


def prepare(text: str) -> str:
    """``text`` ready for the parser's normalisation: Unicode compatibility forms folded (full-width digits,
    ``㎝``), ``°`` spelled out, sign words and lone signs joined to their number, decimal commas made points.

    Raises :class:`NumberError` for digits of other scripts, fractions, ranges and ``1,500``-style numbers."""
    t = unicodedata.normalize("NFKC", text).replace("μm", " um ").replace("°", " degrees ")
    for ch in t:
        if ord(ch) > 127 and (unicodedata.category(ch) in ("Nd", "Nl", "No") or ch == "\u2044"):
            raise NumberError(f"the number character {ch!r} ({unicodedata.name(ch, 'unnamed')}) is not understood; "
                              "write numbers with the digits 0-9 and a decimal point, e.g. '10.5 cm'")
    if m := _FRACTION.search(t):
        raise NumberError(f"{quote(m.group(0))} looks like a fraction; write a decimal number, e.g. '0.5'")
    if m := _RANGE.search(t):
        raise NumberError(f"{quote(m.group(0))} is a range or a sum; give one number, e.g. '10 cm'")
    t = _SIGN_WORD.sub(lambda m: "-" if m.group(1).lower() != "plus" else "+", t)
    t = _LONE_SIGN.sub(r"\1", t)

    def comma(m: re.Match[str]) -> str:
        if len(m.group(2)) == 3:
            raise NumberError(f"{quote(m.group(0))} is ambiguous: a thousands separator ({m.group(1)}{m.group(2)}) "
                              f"or a decimal comma ({m.group(1)}.{m.group(2)})? write it without the comma")
        return f"{m.group(1)}.{m.group(2)}"

    return _DECIMAL_COMMA.sub(comma, t)


# ---------------------------------------------------------------------- after normalisation
def check_distance(value_m: float, literal: str, limit_m: float) -> float:
    """``value_m`` when it is finite and at most ``limit_m`` long; NumberError quoting ``literal`` otherwise."""
    if not math.isfinite(value_m):
        raise NumberError(f"the distance {quote(literal)} is not a finite number; say e.g. '10 cm'")
    if abs(value_m) > limit_m:
        raise NumberError(f"the distance {quote(literal)} is {abs(value_m):.3g} m; a move on this table is at most "
                          f"{limit_m:.2f} m (its diagonal)")
    return value_m


def check_turn(value_deg: float, literal: str) -> float:
    """``value_deg`` when it is finite and within +-:data:`MAX_TURN_DEG`; NumberError quoting ``literal``."""
    if not math.isfinite(value_deg):
        raise NumberError(f"the angle {quote(literal)} is not a finite number; say e.g. '45 degrees'")
    if abs(value_deg) > MAX_TURN_DEG:
        raise NumberError(f"the angle {quote(literal)} is {abs(value_deg):.4g} degrees; a rotation is at most "
                          f"{MAX_TURN_DEG:g} degrees either way")
    return value_deg


_NEXT_WORD = re.compile(r"\s+([a-z]+)\b")


def _unit_after(clean: str, end: int, tail: str) -> str:
    """The unit word right after a number: attached (``10cm``) or the next word."""
    if tail:
        return tail
    m = _NEXT_WORD.match(clean, end)
    return m.group(1) if m else ""


def _literal(m: re.Match[str]) -> str:
    """The number as written, without a sentence's full stop (``region 1.``)."""
    lit = m.group("lit")
    if lit.endswith(".") and not _VALID.fullmatch(lit) and _VALID.fullmatch(lit.rstrip(".")):
        return lit.rstrip(".")
    return lit


def check_quantities(clean: str, limit_m: float, name_words: frozenset[str] = frozenset()) -> None:
    """Refuse every number in the normalised command ``clean`` that cannot be meant (module docstring).

    ``limit_m``: the longest distance allowed (:func:`max_distance_m`); ``name_words``: the words of the
    scene's object, region and person names, which are never read as units or numbers."""
    for m in _LITERAL.finditer(clean):
        lit, tail = _literal(m), m.group("tail")
        if len(lit) > MAX_NUMBER_CHARS:
            raise NumberError(f"the number {quote(lit)} has {len(lit)} characters; numbers in commands have at "
                              f"most {MAX_NUMBER_CHARS} (say e.g. '10 cm')")
        if not _VALID.fullmatch(lit):
            raise NumberError(f"{quote(lit)} is not a number; write e.g. '10.5' (one decimal point)")
        value = float(lit)
        if not math.isfinite(value):
            raise NumberError(f"the number {quote(lit)} is too large to be a finite number")
        if tail and (lit + tail) in name_words:  # "3d printer"
            continue
        unit = _unit_after(clean, m.end("lit"), tail)
        if unit in name_words:
            continue
        if unit in DISTANCE_UNITS:
            check_distance(value * DISTANCE_UNITS[unit], f"{lit} {unit}", limit_m)
        elif unit in ANGLE_UNITS:
            check_turn(value * ANGLE_UNITS[unit], f"{lit} {unit}")
        elif unit in UNSUPPORTED_UNITS:
            raise NumberError(f"{quote(f'{lit} {unit}')}: the unit {unit!r} is not understood; say distances in mm, "
                              "cm or m and angles in degrees or rad")
        elif tail and tail not in ORDINAL_SUFFIXES:
            raise NumberError(f"{quote(lit + tail)}: {tail!r} is not a unit; say e.g. '{lit} cm' or '{lit} degrees'")
    words = clean.split()
    for i, w in enumerate(words):
        bare = w.lstrip("+-")
        if bare in name_words:
            continue
        if bare in NOT_FINITE_WORDS:
            raise NumberError(f"{quote(w)} is not a finite number; say the distance or angle in digits, e.g. '10 cm'")
        if not (bare in DISTANCE_UNITS or bare in ANGLE_UNITS or bare in UNSUPPORTED_UNITS):
            continue
        before = words[i - 1] if i else ""
        if _VALID.fullmatch(before.rstrip(".")) or before in NUMBER_WORDS:
            continue
        raise NumberError(f"{quote(f'{before} {w}'.strip())}: how many {w}? say the number in digits, e.g. '10 {w}'")

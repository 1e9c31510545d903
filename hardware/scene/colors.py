"""Colour names for scene files: CSS names (and ``#rrggbb``) -> RGBA in [0, 1].

Names are case-insensitive and ignore spaces, ``-`` and ``_`` (``"Light Blue"`` == ``"lightblue"``).
"""

from __future__ import annotations

import difflib
import re

__all__ = ["RGBA", "CSS_COLORS", "known_color_names", "parse_color"]

RGBA = tuple[float, float, float, float]

#: A subset of the CSS named colours, as 8-bit RGB.
CSS_COLORS: dict[str, tuple[int, int, int]] = {
    "black": (0, 0, 0),
    "white": (255, 255, 255),
    "gray": (128, 128, 128),
    "grey": (128, 128, 128),
    "darkgray": (169, 169, 169),
    "darkgrey": (169, 169, 169),
    "lightgray": (211, 211, 211),
    "lightgrey": (211, 211, 211),
    "silver": (192, 192, 192),
    "red": (255, 0, 0),
    "darkred": (139, 0, 0),
    "maroon": (128, 0, 0),
    "crimson": (220, 20, 60),
    "pink": (255, 192, 203),
    "hotpink": (255, 105, 180),
    "orange": (255, 165, 0),
    "darkorange": (255, 140, 0),
    "coral": (255, 127, 80),
    "gold": (255, 215, 0),
    "yellow": (255, 255, 0),
    "beige": (245, 245, 220),
    "ivory": (255, 255, 240),
    "tan": (210, 180, 140),
    "brown": (165, 42, 42),
    "chocolate": (210, 105, 30),
    "olive": (128, 128, 0),
    "green": (0, 128, 0),
    "darkgreen": (0, 100, 0),
    "lime": (0, 255, 0),
    "lightgreen": (144, 238, 144),
    "teal": (0, 128, 128),
    "cyan": (0, 255, 255),
    "aqua": (0, 255, 255),
    "turquoise": (64, 224, 208),
    "blue": (0, 0, 255),
    "lightblue": (173, 216, 230),
    "skyblue": (135, 206, 235),
    "darkblue": (0, 0, 139),
    "navy": (0, 0, 128),
    "royalblue": (65, 105, 225),
    "purple": (128, 0, 128),
    "violet": (238, 130, 238),
    "indigo": (75, 0, 130),
    "magenta": (255, 0, 255),
    "fuchsia": (255, 0, 255),
}

_HEX = re.compile(r"^#([0-9a-fA-F]{6})([0-9a-fA-F]{2})?$")


def known_color_names() -> list[str]:
    """All accepted colour names, sorted."""
    return sorted(CSS_COLORS)


def _normalise(name: str) -> str:
    return re.sub(r"[\s_\-]+", "", name).lower()


def parse_color(value: str) -> RGBA:
    """Colour name or ``#rrggbb`` / ``#rrggbbaa`` -> RGBA floats in [0, 1].

    Raises ``ValueError`` listing the known names (and the closest one) for an unknown colour.
    """
    text = value.strip()
    match = _HEX.match(text)
    if match:
        rgb, alpha = match.group(1), match.group(2) or "ff"
        channels = [int(rgb[i : i + 2], 16) for i in (0, 2, 4)] + [int(alpha, 16)]
        r, g, b, a = (c / 255.0 for c in channels)
        return (r, g, b, a)
    key = _normalise(text)
    if key in CSS_COLORS:
        r, g, b = (c / 255.0 for c in CSS_COLORS[key])
        return (r, g, b, 1.0)
    close = difflib.get_close_matches(key, CSS_COLORS, n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    raise ValueError(
        f"unknown colour {value!r}{hint}; use '#rrggbb' or one of: {', '.join(known_color_names())}"
    )

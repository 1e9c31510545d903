"""A top-down map of the table drawn with terminal cells (rich :class:`~rich.text.Text`).

The view is the robot's: it stands at the bottom edge (table frame -x), the far edge (+x) is at the top
and the robot's left (+y) is on the left of the screen. So a screen column grows with -y, a row with -x.
A terminal cell is about twice as tall as it is wide, so one row covers ``2 * s`` metres of x when a
column covers ``s`` metres of y.

Layers, bottom to top: the table (friction patches shaded), regions (tinted, labelled), targets (shaded
outlines in the object's colour; a via point or parking spot dotted), objects (filled footprints in their colour, labelled; ``?`` where the tracker lost one), people (``@``
and a name, clamped to the map's border when they stand further off) and the hand (``+``) when known.

:func:`render_map` is a pure function of the scene and the poses, so it is tested without a terminal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from rich.style import Style
from rich.text import Text

from hardware.geometry import Pose2D
from hardware.scene import Scene

__all__ = ["MapConfig", "MapGrid", "fit_label", "fit_size", "map_extent", "points_in_polygon", "render_map"]

TABLE_BG = "#2b3a2b"
OFF_TABLE_BG = "#101010"
REGION_BG = "#3a3a5c"
PATCH_BG = "#46402a"
TARGET_CHAR = "░"
WAYPOINT_CHAR = "·"
LOST_CHAR = "?"
PERSON_CHAR = "@"
HAND_CHAR = "+"


@dataclass(frozen=True)
class MapConfig:
    """What the map shows around the table (metres)."""

    margin_m: float = 0.06
    """Border drawn around the table top."""
    max_person_distance_m: float = 0.25
    """People further than this beyond the table edge are drawn on the border, at their bearing."""
    cell_aspect: float = 2.0
    """Height / width of one terminal cell."""


@dataclass
class MapGrid:
    """The sampled map: ``chars`` and ``styles`` per cell (rows x cols), the metric extent and the scale."""

    rows: int
    cols: int
    x_max: float
    y_max: float
    col_m: float
    """Metres of table y per column."""
    row_m: float
    """Metres of table x per row."""
    chars: list[list[str]] = field(default_factory=list)
    styles: list[list[Style]] = field(default_factory=list)

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        """(row, col) of the table point (x, y) (m), clamped to the grid."""
        r = int((self.x_max - x) / self.row_m)
        c = int((self.y_max - y) / self.col_m)
        return min(max(r, 0), self.rows - 1), min(max(c, 0), self.cols - 1)

    def centres(self) -> np.ndarray:
        """(rows, cols, 2) table (x, y) of every cell centre, m."""
        xs = self.x_max - (np.arange(self.rows) + 0.5) * self.row_m
        ys = self.y_max - (np.arange(self.cols) + 0.5) * self.col_m
        return np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1)

    def to_text(self) -> Text:
        """The grid as rich Text, one span per run of equally styled cells (cheap to draw)."""
        text = Text(no_wrap=True, overflow="crop")
        for r in range(self.rows):
            row_chars, row_styles = self.chars[r], self.styles[r]
            start = 0
            for c in range(1, self.cols + 1):
                if c == self.cols or row_styles[c] != row_styles[start]:
                    text.append("".join(row_chars[start:c]), row_styles[start])
                    start = c
            if r < self.rows - 1:
                text.append("\n")
        return text


def points_in_polygon(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Even-odd rule: which of ``points`` (..., 2) lie inside the simple polygon ``poly`` (K, 2). Shape (...)."""
    p = np.asarray(points, dtype=float)
    px, py = p[..., 0], p[..., 1]
    inside = np.zeros(px.shape, dtype=bool)
    k = len(poly)
    for i in range(k):
        x0, y0 = poly[i]
        x1, y1 = poly[(i + 1) % k]
        crosses = (y0 > py) != (y1 > py)
        with np.errstate(divide="ignore", invalid="ignore"):
            x_at = x0 + (py - y0) * (x1 - x0) / (y1 - y0)
        inside ^= crosses & (px < x_at)
    return inside


def _hex(rgba: tuple[float, ...]) -> str:
    r, g, b = (int(round(255 * min(max(v, 0.0), 1.0))) for v in rgba[:3])
    return f"#{r:02x}{g:02x}{b:02x}"


def _ink_on(rgba: tuple[float, ...]) -> str:
    lum = 0.2126 * rgba[0] + 0.7152 * rgba[1] + 0.0722 * rgba[2]
    return "black" if lum > 0.5 else "white"


def _outline_cells(grid: MapGrid, poly: np.ndarray) -> set[tuple[int, int]]:
    """Cells along the polygon's edges (sampled at a quarter cell)."""
    cells: set[tuple[int, int]] = set()
    step = min(grid.col_m, grid.row_m) / 4.0
    for i in range(len(poly)):
        a, b = poly[i], poly[(i + 1) % len(poly)]
        n = max(1, int(np.linalg.norm(b - a) / step))
        for t in np.linspace(0.0, 1.0, n + 1):
            x, y = a + t * (b - a)
            r, c = int((grid.x_max - x) / grid.row_m), int((grid.y_max - y) / grid.col_m)
            if 0 <= r < grid.rows and 0 <= c < grid.cols:
                cells.add((r, c))
    return cells


def _put_label(grid: MapGrid, row: int, first: int, last: int, label: str, style: Style,
               allowed: np.ndarray | None = None) -> None:
    """Write ``label`` centred between columns ``first`` and ``last`` of ``row``, cropped to the grid (and
    to the ``allowed`` cells if given)."""
    if not label or not 0 <= row < grid.rows:
        return
    start = first + (last - first + 1 - len(label)) // 2
    for i, ch in enumerate(label):
        c = start + i
        if 0 <= c < grid.cols and (allowed is None or allowed[row, c]):
            grid.chars[row][c] = ch
            grid.styles[row][c] = style


def fit_label(name: str, width: int) -> str:
    """``name`` shortened to ``width`` cells: the whole name; else the initials of a multi-word name
    ("region 1" -> "r1", "large can" -> "lc"); else the first letters."""
    if width <= 0:
        return ""
    if len(name) <= width:
        return name
    words = name.split()
    if len(words) > 1:
        name = "".join(w if w.isdigit() else w[0] for w in words)
    return name[:width]


def map_extent(scene: Scene, config: MapConfig | None = None) -> tuple[float, float, float, float]:
    """``(x_lo, x_hi, y_lo, y_hi)`` (m) the map covers: the table, its border, the people near it."""
    cfg = config or MapConfig()
    hx, hy = np.asarray(scene.table.size, dtype=float) / 2.0 + cfg.margin_m
    x_lo, x_hi, y_lo, y_hi = -hx, hx, -hy, hy
    for person in scene.people:  # room for the people close to the table
        px, py = person.position
        x_lo, x_hi = min(x_lo, max(px, -hx - cfg.max_person_distance_m)), max(x_hi, min(px, hx + cfg.max_person_distance_m))
        y_lo, y_hi = min(y_lo, max(py, -hy - cfg.max_person_distance_m)), max(y_hi, min(py, hy + cfg.max_person_distance_m))
    return float(x_lo), float(x_hi), float(y_lo), float(y_hi)


def fit_size(scene: Scene, width: int, height: int, config: MapConfig | None = None) -> tuple[int, int, float]:
    """``(rows, cols, col_m)`` of the largest map that fits ``width`` x ``height`` cells, aspect kept."""
    cfg = config or MapConfig()
    x_lo, x_hi, y_lo, y_hi = map_extent(scene, cfg)
    width, height = max(int(width), 8), max(int(height), 4)
    col_m = max((y_hi - y_lo) / width, (x_hi - x_lo) / (cfg.cell_aspect * height))
    row_m = cfg.cell_aspect * col_m
    cols, rows = max(1, math.ceil((y_hi - y_lo) / col_m - 1e-9)), max(1, math.ceil((x_hi - x_lo) / row_m - 1e-9))
    return min(rows, height), min(cols, width), col_m


def render_map(scene: Scene, poses: dict[str, Pose2D], width: int, height: int,
               targets: dict[str, Pose2D] | None = None, active: str | None = None,
               hand_xy: tuple[float, float] | None = None, config: MapConfig | None = None,
               waypoint: tuple[str, Pose2D] | None = None, lost: frozenset[str] | set[str] = frozenset()) -> MapGrid:
    """Sample the scene into at most ``width`` x ``height`` cells.

    ``poses``: object name -> tracked pose (m, rad; missing names use the scene file's pose);
    ``targets``: object name -> target pose (drawn as outlines); ``active``: the object being moved (its
    label is bold and underlined); ``hand_xy``: the wrist or fingertip position (m) to mark;
    ``waypoint``: (object, pose) of an intermediate move (a via point or a parking spot), drawn dotted;
    ``lost``: objects the tracker reports lost (drawn with ``?`` at their last known pose)."""
    cfg = config or MapConfig()
    targets = targets or {}
    x_lo, x_hi, y_lo, y_hi = map_extent(scene, cfg)
    rows, cols, col_m = fit_size(scene, width, height, cfg)
    row_m = cfg.cell_aspect * col_m
    grid = MapGrid(rows, cols, x_hi, y_hi, col_m, row_m)
    centres = grid.centres()

    bg = np.full((rows, cols), OFF_TABLE_BG, dtype=object)
    chars = np.full((rows, cols), " ", dtype=object)
    fg = np.full((rows, cols), "grey50", dtype=object)
    half = np.asarray(scene.table.size) / 2.0
    on_table = (np.abs(centres[..., 0]) <= half[0]) & (np.abs(centres[..., 1]) <= half[1])
    bg[on_table] = TABLE_BG
    for patch in scene.table.patches:
        bg[points_in_polygon(centres, patch.rectangle()) & on_table] = PATCH_BG
    region_cells = []
    for region in scene.regions:
        inside = points_in_polygon(centres, region.rectangle())
        if not inside.any():  # smaller than a cell: mark its centre
            inside = np.zeros_like(inside)
            inside[grid.cell_of(*region.center)] = True
        bg[inside] = REGION_BG
        region_cells.append((region, inside))

    filled: dict[str, np.ndarray] = {}
    for obj in scene.objects:
        pose = poses.get(obj.name, obj.pose2d)
        inside = points_in_polygon(centres, obj.footprint(pose))
        if not inside.any():
            inside = np.zeros_like(inside)
            inside[grid.cell_of(pose.x, pose.y)] = True
        filled[obj.name] = inside

    outlines = [(name, target, TARGET_CHAR) for name, target in targets.items()]
    if waypoint is not None:
        outlines.append((waypoint[0], waypoint[1], WAYPOINT_CHAR))
    for name, target, mark in outlines:  # under the objects
        obj = scene.object(name)
        for r, c in _outline_cells(grid, obj.footprint(target)):
            chars[r, c] = mark
            fg[r, c] = _hex(obj.rgba())

    grid.chars = chars.tolist()
    cache: dict[tuple[str, str], Style] = {}
    grid.styles = [[cache.setdefault((fg[r, c], bg[r, c]), Style(color=fg[r, c], bgcolor=bg[r, c]))
                    for c in range(cols)] for r in range(rows)]
    for region, inside in region_cells:  # label on the region's top row
        rr, cc = np.nonzero(inside)
        _put_label(grid, int(rr.min()), int(cc.min()), int(cc.max()),
                   fit_label(region.name, int(cc.max() - cc.min() + 1)), Style(color="#b0b0ff", bgcolor=REGION_BG))

    for obj in scene.objects:
        inside = filled[obj.name]
        colour = _hex(obj.rgba())
        ink = _ink_on(obj.rgba())
        style = Style(color=ink, bgcolor=colour)
        is_lost = obj.name in lost
        for r, c in zip(*np.nonzero(inside), strict=True):  # a target outline under it stays visible
            keep = grid.chars[r][c] in (TARGET_CHAR, WAYPOINT_CHAR)
            grid.chars[r][c] = LOST_CHAR if is_lost else (grid.chars[r][c] if keep else " ")
            grid.styles[r][c] = style
        rr, cc = np.nonzero(inside)
        row = int(round(rr.mean()))
        row_cols = cc[rr == row] if np.any(rr == row) else cc
        label = fit_label(obj.name + ("?" if is_lost else ""), int(row_cols.max() - row_cols.min() + 1))
        label_style = style + Style(bold=True, underline=obj.name == active)
        _put_label(grid, row, int(row_cols.min()), int(row_cols.max()), label, label_style, inside)

    for person in scene.people:
        r, c = grid.cell_of(*person.position)
        grid.chars[r][c] = PERSON_CHAR
        grid.styles[r][c] = Style(color="bright_yellow", bgcolor=grid.styles[r][c].bgcolor, bold=True)
        name_row = r + 1 if r + 1 < rows else r - 1
        _put_label(grid, name_row, c, c, person.name, Style(color="yellow", bgcolor=OFF_TABLE_BG))
    if hand_xy is not None and np.all(np.isfinite(hand_xy)):
        r, c = grid.cell_of(float(hand_xy[0]), float(hand_xy[1]))
        grid.chars[r][c] = HAND_CHAR
        grid.styles[r][c] = Style(color="bright_white", bgcolor=grid.styles[r][c].bgcolor, bold=True)
    return grid

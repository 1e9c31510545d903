"""The top-down map: orientation (robot at the bottom, its left on the left), footprints, targets, labels."""

from __future__ import annotations

import numpy as np
import pytest

from dexmove_app.rig import load_scene_arg
from dexmove_app.tui.map_view import PERSON_CHAR, TARGET_CHAR, fit_label, points_in_polygon, render_map
from hardware.geometry import Pose2D


@pytest.fixture(scope="module")
def desk():
    return load_scene_arg("default")


def _cells(grid, name_colour_bg):
    return {(r, c) for r in range(grid.rows) for c in range(grid.cols)
            if str(grid.styles[r][c].bgcolor.name) == name_colour_bg}


def test_points_in_polygon_square_and_concave():
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    pts = np.array([[0.5, 0.5], [1.5, 0.5], [-0.1, 0.2], [0.99, 0.01]])
    assert points_in_polygon(pts, square).tolist() == [True, False, False, True]
    ell = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], dtype=float)  # an L: (1.5, 1.5) is outside
    assert points_in_polygon(np.array([[1.5, 1.5], [0.5, 1.5], [1.5, 0.5]]), ell).tolist() == [False, True, True]
    grid = np.zeros((3, 4, 2)) + 0.5
    assert points_in_polygon(grid, square).shape == (3, 4)


def test_orientation_far_edge_up_robot_left_on_the_left(desk):
    grid = render_map(desk, {}, 60, 30)
    r_far, _ = grid.cell_of(0.45, 0.0)
    r_near, _ = grid.cell_of(-0.45, 0.0)
    _, c_left = grid.cell_of(0.0, 0.35)
    _, c_right = grid.cell_of(0.0, -0.35)
    assert r_far < r_near and c_left < c_right
    # about two metres of table y per metre of x on screen: cells are twice as tall as wide
    assert grid.row_m == pytest.approx(2 * grid.col_m)
    assert grid.cols <= 60 and grid.rows <= 30
    # region 1 (y = +0.28) is drawn on the left half, region 2 on the right, both on the far half
    text = grid.to_text().plain.splitlines()
    r1 = next((r, line.index("r1")) for r, line in enumerate(text) if "r1" in line)
    r2 = next((r, line.index("r2")) for r, line in enumerate(text) if "r2" in line)
    assert r1[1] < r2[1] and r1[0] < grid.rows / 2
    person_row = next(r for r, line in enumerate(text) if PERSON_CHAR in line)
    assert person_row < r_far  # the person stands beyond the far edge


def test_objects_are_filled_in_their_colour_and_follow_their_pose(desk):
    book = desk.object("book")
    grid = render_map(desk, {}, 80, 40)
    blue = _cells(grid, "#0000ff")
    assert blue, "the blue book is drawn filled"
    area_cells = len(blue) * grid.col_m * grid.row_m
    assert area_cells == pytest.approx(0.21 * 0.15, rel=0.35)
    centre = np.mean([grid.centres()[r, c] for r, c in blue], axis=0)
    assert np.allclose(centre, [book.pose2d.x, book.pose2d.y], atol=0.03)
    moved = render_map(desk, {"book": Pose2D(0.2, -0.3, 0.0)}, 80, 40)
    centre2 = np.mean([moved.centres()[r, c] for r, c in _cells(moved, "#0000ff")], axis=0)
    assert np.allclose(centre2, [0.2, -0.3], atol=0.03)
    assert "book" in moved.to_text().plain


def test_targets_are_outlines_and_the_active_label_is_underlined(desk):
    target = Pose2D(0.30, 0.25, np.pi / 2)
    grid = render_map(desk, {}, 80, 40, targets={"book": target}, active="book")
    outline = [(r, c) for r in range(grid.rows) for c in range(grid.cols) if grid.chars[r][c] == TARGET_CHAR]
    assert outline
    pts = np.array([grid.centres()[r, c] for r, c in outline])
    # the outline surrounds the target: centred on it, rotated (0.15 m along x, 0.21 m along y)
    assert np.allclose(pts.mean(axis=0), [0.30, 0.25], atol=0.03)
    assert np.ptp(pts[:, 1]) > np.ptp(pts[:, 0])
    label_cells = [(r, c) for r in range(grid.rows) for c in range(grid.cols)
                   if grid.chars[r][c] in "book" and grid.styles[r][c].underline]
    assert len(label_cells) == 4


def test_lost_objects_are_marked(desk):
    grid = render_map(desk, {}, 80, 40, lost={"book"})
    text = grid.to_text().plain
    assert "book?" in text and text.count("?") > 10  # filled with ? at the last known pose
    assert "?" not in render_map(desk, {}, 80, 40).to_text().plain


def test_hand_marker_and_small_terminal(desk):
    grid = render_map(desk, {}, 60, 30, hand_xy=(0.0, -0.1))
    r, c = grid.cell_of(0.0, -0.1)
    assert grid.chars[r][c] == "+"
    tiny = render_map(desk, {}, 8, 4)
    assert tiny.rows <= 4 and tiny.cols <= 8 and all(tiny.chars)


def test_fit_label():
    assert fit_label("keyboard", 20) == "keyboard"
    assert fit_label("keyboard", 5) == "keybo"
    assert fit_label("large can", 4) == "lc"
    assert fit_label("region 12", 3) == "r12"
    assert fit_label("book", 0) == ""

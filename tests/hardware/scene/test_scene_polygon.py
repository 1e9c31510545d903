"""Footprint polygons: hulls, the separating-axis overlap test and distances."""

from __future__ import annotations

import numpy as np
import pytest

from hardware.scene.polygon import (
    circle_polygon,
    convex_hull_2d,
    overlap_depth,
    polygon_area,
    polygon_distance,
    rectangle,
)


def test_hull_is_ccw_and_drops_inner_and_collinear_points():
    pts = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5], [0.5, 0.0]])
    hull = convex_hull_2d(pts)
    assert len(hull) == 4 and polygon_area(hull) == pytest.approx(1.0)


def test_overlap_depth_signs():
    a = rectangle((0.0, 0.0), (0.1, 0.1))
    assert overlap_depth(a, rectangle((0.1, 0.0), (0.1, 0.1))) == pytest.approx(0.0, abs=1e-12)  # touching
    assert overlap_depth(a, rectangle((0.08, 0.0), (0.1, 0.1))) == pytest.approx(0.02)
    assert overlap_depth(a, rectangle((0.15, 0.0), (0.1, 0.1))) == pytest.approx(-0.05)
    # rotated square whose corner pokes 0.01 m into a
    diamond = rectangle((0.05 + 0.05 * np.sqrt(2) - 0.01, 0.0), (0.1, 0.1), np.pi / 4)
    assert overlap_depth(a, diamond) == pytest.approx(0.01, abs=1e-9)


def test_polygon_distance():
    a = rectangle((0.0, 0.0), (0.1, 0.1))
    assert polygon_distance(a, rectangle((0.3, 0.0), (0.1, 0.1))) == pytest.approx(0.2)
    assert polygon_distance(a, circle_polygon((0.0, 0.2), 0.05)) == pytest.approx(0.1)
    assert polygon_distance(a, rectangle((0.05, 0.0), (0.1, 0.1))) == 0.0

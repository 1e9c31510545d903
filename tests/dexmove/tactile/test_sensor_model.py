"""The fisheye sensor model: projection, rays, marker pixels, displacement Jacobians."""

from __future__ import annotations

import numpy as np
import pytest

from hardware.tactile_layout import NUM_MARKERS, marker_layout
from hardware.tactile_vision import SensorModel, SensorModelConfig


def test_project_and_rays_are_inverse(model):
    rng = np.random.default_rng(0)
    u = rng.uniform(100, 540, 50)
    v = rng.uniform(40, 440, 50)
    back = model.project(model.rays(u, v))
    np.testing.assert_allclose(back, np.stack([u, v], 1), atol=1e-9)


def test_pole_marker_is_at_the_principal_point_and_rings_at_f_alpha(model):
    px = model.marker_px
    assert px.shape == (NUM_MARKERS, 2)
    np.testing.assert_allclose(px[0], model.principal_point, atol=1e-9)
    radius = np.linalg.norm(px - np.array(model.principal_point), axis=1)
    np.testing.assert_allclose(radius, model.focal_px * marker_layout().polar_rad, atol=1e-9)
    # 160 deg vertical field of view across 480 rows
    assert model.focal_px == pytest.approx(240 / np.deg2rad(80))


def test_jacobian_matches_finite_differences(model):
    lay = model.layout
    r = model.config.radius_m
    h = 1e-7
    for k in (0, 5, 14, 30):
        for col, e in enumerate((lay.e1[k], lay.e2[k])):
            moved = lay.normals[k] + e * h / r
            d = (model.project(moved) - model.project(lay.normals[k])) / h
            np.testing.assert_allclose(d, model.marker_jacobians[k][:, col], rtol=1e-4, atol=1.0)  # px per metre, entries ~1e4


def test_tangent_map_gives_pole_pixels_of_metric_shear(model):
    s = np.array([2e-4, -1e-4])  # metres along (e1, e2)
    for k in (0, 9, 32):
        img = model.marker_jacobians[k] @ s
        np.testing.assert_allclose(model.image_to_tangent_pole_px[k] @ img, s * model.pole_px_per_m, rtol=1e-9)


def test_config_rejects_bad_values():
    with pytest.raises(ValueError, match="fov_rad"):
        SensorModelConfig(fov_rad=0.0)
    with pytest.raises(ValueError, match="too small"):
        SensorModel(SensorModelConfig(width_px=8))


def test_one_pixel_ray_is_the_rays_of_that_pixel(model):
    cx, cy = model.principal_point
    for u, v in [(cx, cy), (cx + 0.3, cy), (12.5, 400.25), (630.0, 5.0), (cx, 2.0)]:
        np.testing.assert_allclose(model.ray(u, v), model.rays(u, v), atol=1e-12)
    assert np.linalg.norm(model.ray(100.0, 100.0)) == pytest.approx(1.0)

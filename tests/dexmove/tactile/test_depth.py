"""Depth from brightness: the per-marker inpainting of each frame equals the whole-map normalised
convolution, and the masks and the peak fit see the same pixels."""

from __future__ import annotations

import numpy as np
import pytest

from dexmove.tactile import Indenter, Press
from hardware.tactile_vision import DepthConfig, DepthEstimator, inpaint_normalized


@pytest.fixture()
def estimator(model, true_lut, reference_frames):
    est = DepthEstimator(model, true_lut)
    est.set_reference(reference_frames[0], model.marker_px)
    return est


def _whole_map_relative_difference(est: DepthEstimator, image: np.ndarray, marker_px: np.ndarray) -> np.ndarray:
    """``I / I_ref - 1`` with the current image inpainted over the whole map (the computation before the
    per-marker patches), unsmoothed."""
    img = est.shrink(image)
    mask = est.marker_mask(marker_px)
    bg = inpaint_normalized(img, mask, est.config.inpaint_sigma_px)
    return bg * est._inv_ref - est.cap.astype(np.float32)


def test_per_marker_inpainting_equals_the_whole_map_one(model, renderer, estimator):
    rng = np.random.default_rng(5)
    for _ in range(4):
        press = Press.at(model, rng.uniform(0.1, 0.9), rng.uniform(-np.pi, np.pi), rng.uniform(3e-4, 1.5e-3),
                         Indenter("flat"), tuple(rng.normal(0, 3e-4, 2)))
        img = renderer.render([press]).image
        markers = model.marker_px + rng.uniform(-6.0, 6.0, model.marker_px.shape)  # most move a map pixel or more
        estimator.relative_difference(img, markers)
        want = _whole_map_relative_difference(estimator, img, markers)
        np.testing.assert_allclose(estimator.last_raw, want, atol=2e-6)
        np.testing.assert_array_equal(estimator.last_mask,
                                      estimator.marker_mask(markers) | estimator.marker_mask(model.marker_px))


def test_markers_at_rest_mask_the_reference_disks_only(model, renderer, estimator):
    img = renderer.render().image
    rel = estimator.relative_difference(img, model.marker_px)
    np.testing.assert_array_equal(estimator.last_mask, estimator.marker_mask(model.marker_px))
    assert np.abs(rel[estimator.cap]).max() < 0.05  # unloaded: no brightness change


def test_unsmoothed_maps_are_fresh_arrays(model, renderer, true_lut, reference_frames):
    est = DepthEstimator(model, true_lut, DepthConfig(smooth_sigma_px=0.0))
    est.set_reference(reference_frames[0], model.marker_px)
    a = est.relative_difference(renderer.render().image, model.marker_px)
    a_copy = a.copy()
    press = Press.at(model, 0.3, 0.2, 1e-3, Indenter("flat"))
    b = est.relative_difference(renderer.render([press]).image, model.marker_px)
    assert b is not a and np.array_equal(a, a_copy)  # a caller may keep the map it got
    assert b.max() > a.max() + 0.05


def test_the_peak_is_the_press(model, renderer, estimator, true_lut):
    press = Press.at(model, 0.5, 1.0, 1.2e-3, Indenter("sphere"))
    fr = renderer.render([press])
    rel = estimator.relative_difference(fr.image, model.marker_px)
    G, peak_px = estimator.peak(rel)
    assert G == pytest.approx(fr.depth_m, abs=0.1e-3)
    assert np.linalg.norm(peak_px - model.project(press.direction)) < 4.0

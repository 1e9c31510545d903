"""The synthetic sensor renderer and its ground truth."""

from __future__ import annotations

import numpy as np
import pytest

from dexmove.tactile import Indenter, Press, SensorRenderer
from hardware.tactile_vision import match_to_layout, segment_markers


def test_unloaded_frame_shows_all_markers_where_the_model_puts_them(model, renderer):
    fr = renderer.render()
    assert fr.image.shape == (480, 640) and fr.image.dtype == np.uint8
    assert fr.depth_m == 0.0 and np.abs(fr.displacement_px).max() < 1e-9
    pos, found = match_to_layout(segment_markers(fr.image), model.marker_px, 10.0)
    assert found.all()
    assert np.abs(pos - model.marker_px).max() < 0.3
    assert fr.image[0, 0] < 20  # the shell beyond the cap is dark


def test_renders_are_deterministic_per_seed(model):
    a = SensorRenderer(model, seed=3).render().image
    b = SensorRenderer(model, seed=3).render().image
    c = SensorRenderer(model, seed=4).render().image
    assert np.array_equal(a, b) and not np.array_equal(a, c)


@pytest.mark.parametrize("shape", ["sphere", "flat"])
def test_press_truth(model, renderer, shape):
    press = Press.at(model, 0.5, 1.0, 0.0008, Indenter(shape), (3e-4, 0.0))
    fr = renderer.render([press], noise=False)
    assert fr.depth_m == pytest.approx(0.0008, rel=0.02)
    assert fr.indentation_m.max() <= 0.0008 + 1e-9
    # shear moves markers near the press, not those on the far side
    near = np.argsort(np.linalg.norm(model.marker_px - model.project(press.direction), axis=1))
    assert np.linalg.norm(fr.displacement_px[near[0]]) > 1.0
    assert np.linalg.norm(fr.displacement_px[near[-1]]) < 0.3
    # the indented elastomer is brighter than the unloaded one
    u, v = np.rint(model.project(press.direction)).astype(int)
    assert fr.image[v, u] > renderer.render(noise=False).image[v, u]


def test_occluded_markers_are_not_painted(model, renderer):
    fr = renderer.render(occluded=[4, 20])
    _, found = match_to_layout(segment_markers(fr.image), model.marker_px, 10.0)
    assert not found[4] and not found[20] and found.sum() == 31
    assert not fr.visible[4] and fr.visible[5]


def test_true_lut_is_monotonic(renderer):
    d = np.linspace(0, 0.003, 50)
    rel = renderer.true_relative_difference(d)
    assert rel[0] == 0 and np.all(np.diff(rel) > 0)

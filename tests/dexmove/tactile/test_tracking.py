"""Marker tracking: the tiled Lucas-Kanade gives what Lucas-Kanade gives on the whole image, the search
range bounds what it follows, and its config errors name the field."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from dexmove.tactile import Indenter, Press, TactileProcessor
from hardware.tactile_vision import LKConfig, SparseLKTracker

from .conftest import off_marker


def _whole_image_lk(ref_img, img, ref_px, guess_px, cfg: LKConfig):
    """OpenCV's Lucas-Kanade on the full frames, as the tracker ran it before the tiles."""
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, cfg.max_iterations, cfg.epsilon_px)
    pts, status, err = cv2.calcOpticalFlowPyrLK(
        ref_img, img, ref_px.astype(np.float32).reshape(-1, 1, 2), guess_px.astype(np.float32).reshape(-1, 1, 2),
        winSize=(cfg.window_px, cfg.window_px), maxLevel=cfg.pyramid_levels, criteria=crit,
        flags=cv2.OPTFLOW_USE_INITIAL_FLOW)
    return pts.reshape(-1, 2), (status.ravel() == 1) & (err.ravel() <= cfg.max_error)


def test_tiles_give_the_whole_image_result_on_seeded_presses(model, true_lut, renderer, reference_frames):
    proc = TactileProcessor(true_lut, model=model)
    proc.set_reference(reference_frames)
    ref_img, ref_px = proc._ref_img, proc.reference_px
    tracker = SparseLKTracker()
    tracker.set_reference(ref_img, ref_px)
    rng = np.random.default_rng(21)
    moved = 0.0
    for i in range(6):
        pol, az = rng.uniform(0.1, 0.9), rng.uniform(-np.pi, np.pi)
        if not off_marker(model, pol, az):
            continue
        press = Press.at(model, pol, az, rng.uniform(3e-4, 1.5e-3), Indenter(("sphere", "flat")[i % 2]),
                         tuple(rng.normal(0, 4e-4, 2)))
        fr = renderer.render([press])
        guess = tracker._guess.copy()
        want, want_ok = _whole_image_lk(ref_img, fr.image, ref_px, guess, tracker.config)
        got, ok = tracker.track(fr.image)
        np.testing.assert_array_equal(ok, want_ok)
        assert ok.sum() >= 31
        np.testing.assert_allclose(got[ok], want[ok], atol=0.01)  # float32 rounding of the coordinates only
        np.testing.assert_allclose(got[ok] - ref_px[ok], fr.displacement_px[ok], atol=0.25)
        moved = max(moved, float(np.abs(fr.displacement_px).max()))
    assert moved > 3.0  # the presses sheared the markers by several pixels


def test_motion_beyond_the_search_range_is_lost_not_invented(model, renderer):
    img = renderer.render(noise=False).image
    pts = model.marker_px[12:21]  # central markers: the shifted image still has them
    shifted = np.roll(img, 14, axis=1)  # every marker 14 px to the right
    near = SparseLKTracker(LKConfig(search_px=6))
    near.set_reference(img, pts)
    _, ok = near.track(shifted)
    assert not ok.any()
    far = SparseLKTracker(LKConfig(search_px=18))
    far.set_reference(img, pts)
    got, ok = far.track(shifted)
    assert ok.all()
    np.testing.assert_allclose(got - pts, np.tile([14.0, 0.0], (len(pts), 1)), atol=0.05)


@pytest.mark.parametrize("kwargs, match", [
    ({"search_px": 0}, r"LKConfig.search_px must be in \[1, 128\] px, got 0"),
    ({"search_px": 200}, r"LKConfig.search_px must be in \[1, 128\] px, got 200"),
    ({"window_px": 3}, r"LKConfig.window_px must be >= 5, got 3"),
])
def test_lk_config_errors_name_the_field_and_value(kwargs, match):
    with pytest.raises(ValueError, match=match):
        LKConfig(**kwargs)


def test_a_tile_larger_than_the_image_is_refused():
    tracker = SparseLKTracker(LKConfig(search_px=40))  # 15 + 80 + 4 = 99 px
    with pytest.raises(ValueError, match="lower LKConfig.search_px"):
        tracker.set_reference(np.zeros((64, 200), np.uint8), np.array([[30.0, 30.0]]))


def test_lk_tiles_cover_the_window_and_the_search(model):
    c = LKConfig()
    assert c.tile_px == c.window_px + 2 * c.search_px + 4
    t = SparseLKTracker(c)
    t.set_reference(np.zeros((480, 640), np.uint8), model.marker_px)
    rows, cols = t._grid
    assert rows * cols >= len(model.marker_px)
    # the tiles hold far fewer pixels than the markers' bounding box that LK ran on before
    lo, hi = model.marker_px.min(0) - 31, model.marker_px.max(0) + 31
    assert t._ref.size < 0.5 * np.prod(hi - lo)

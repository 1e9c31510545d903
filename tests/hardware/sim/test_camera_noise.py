"""The simulated depth cameras' errors: distance-dependent noise, edge dropouts, quantisation, mask errors."""

from __future__ import annotations

import numpy as np
import pytest

from hardware.errors import ConfigError
from hardware.sim import CameraNoiseConfig
from hardware.sim.camera_noise import corrupt_frame
from hardware.types import CameraIntrinsics

K = CameraIntrinsics(160, 120, 433.0, 433.0, 79.5, 59.5)


def _scene(z_table: float = 0.7, z_box: float = 0.6) -> tuple[np.ndarray, np.ndarray]:
    """A flat table at ``z_table`` with two boxes (ids 1, 2) 2 px apart standing out of it."""
    depth = np.full((120, 160), z_table, np.float32)
    seg = np.zeros((120, 160), np.int32)
    depth[40:80, 30:70], seg[40:80, 30:70] = z_box, 1
    depth[40:80, 72:110], seg[40:80, 72:110] = z_box, 2
    return depth, seg


def test_depth_noise_grows_with_distance_and_is_quantised():
    cfg = CameraNoiseConfig(dropout_prob=0.0, edge_dropout_prob=0.0, mask_miss_prob=0.0)
    spread = []
    for z in (0.5, 1.0, 2.0):
        depth = np.full((120, 160), z, np.float32)
        noisy, _ = corrupt_frame(depth, np.zeros_like(depth, np.int32), K, cfg, np.random.default_rng(0))
        err = noisy - z
        expected = z * z * cfg.subpixel / (K.fx * cfg.baseline_m)  # Intel's stereo RMS error formula
        assert abs(err.mean()) < 2e-4 + expected / 10
        assert np.std(err) == pytest.approx(np.hypot(expected, 0.001 / np.sqrt(12)), rel=0.15)
        assert np.allclose(np.round(noisy / 0.001) * 0.001, noisy, atol=1e-6)  # whole millimetres
        spread.append(np.std(err))
    assert spread[0] < spread[1] < spread[2]
    far = corrupt_frame(np.full((4, 4), 3.5, np.float32), np.zeros((4, 4), np.int32), K, cfg, np.random.default_rng(0))[0]
    near = corrupt_frame(np.full((4, 4), 0.1, np.float32), np.zeros((4, 4), np.int32), K, cfg, np.random.default_rng(0))[0]
    assert not far.any() and not near.any()  # beyond the range: invalid


def test_missing_pixels_gather_at_depth_edges():
    depth, seg = _scene()
    noisy, _ = corrupt_frame(depth, seg, K, CameraNoiseConfig(), np.random.default_rng(1))
    missing = noisy == 0
    edge = np.zeros_like(missing)
    edge[39:41, 30:70] = edge[79:81, 30:70] = edge[40:80, 29:31] = edge[40:80, 69:71] = True
    assert missing[edge].mean() > 0.3 and missing[~edge].mean() < 0.01


def test_mask_errors_are_seeded_and_bounded():
    depth, seg = _scene()
    cfg = CameraNoiseConfig(mask_miss_prob=0.0, mask_merge_prob=0.0, mask_boundary_px=2)
    a = corrupt_frame(depth, seg, K, cfg, np.random.default_rng(3))[1]
    b = corrupt_frame(depth, seg, K, cfg, np.random.default_rng(3))[1]
    assert np.array_equal(a, b)
    for i in (1, 2):
        area, true = np.sum(a == i), np.sum(seg == i)
        assert 0.8 * true < area < 1.25 * true  # the boundary moved by at most 2 px
    missed = corrupt_frame(depth, seg, K, CameraNoiseConfig(mask_miss_prob=1.0), np.random.default_rng(0))[1]
    assert not missed.any()
    merged = corrupt_frame(depth, seg, K, CameraNoiseConfig(mask_miss_prob=0.0, mask_merge_prob=1.0,
                                                            mask_boundary_px=0), np.random.default_rng(0))[1]
    assert np.array_equal(np.unique(merged), [0, 1]) and np.sum(merged == 1) == np.sum(seg > 0)  # touching: one mask


def test_ideal_changes_nothing_and_bad_values_are_refused():
    depth, seg = _scene()
    d, s = corrupt_frame(depth, seg, K, CameraNoiseConfig.ideal(), np.random.default_rng(0))
    assert d is depth and s is seg and CameraNoiseConfig.ideal().is_ideal and not CameraNoiseConfig().is_ideal
    with pytest.raises(ConfigError, match="dropout_prob must be in"):
        CameraNoiseConfig(dropout_prob=2.0)
    with pytest.raises(ConfigError, match="max_range_m must exceed"):
        CameraNoiseConfig(min_range_m=1.0, max_range_m=0.5)


def test_dark_objects_lose_depth_pixels_and_colour_varies():
    from hardware.sim.camera_noise import corrupt_color, relative_luminance

    cfg = CameraNoiseConfig(dropout_prob=0.0, edge_dropout_prob=0.0, mask_miss_prob=0.0, mask_merge_prob=0.0)
    depth, seg = _scene()
    lum = np.array([1.0, 0.0, 0.5])  # background, a black box (id 1), a grey one (id 2)
    noisy, _ = corrupt_frame(depth, seg, K, cfg, np.random.default_rng(0), lum)
    inner = np.zeros_like(seg, bool)
    inner[45:75, 35:65] = True  # away from the edges
    black = (noisy[inner & (seg == 1)] == 0).mean()
    assert black == pytest.approx(cfg.dark_dropout_prob, abs=0.05)
    assert (noisy[seg == 2] == 0).mean() < 0.01 and (noisy[seg == 0] == 0).mean() < 0.01
    assert relative_luminance(np.array([1.0, 1.0, 1.0])) == pytest.approx(1.0)
    rgb = np.full((4, 4, 3), 100, np.uint8)
    out = corrupt_color(rgb, np.array([1.05, 1.0, 0.95]), CameraNoiseConfig(exposure_sigma=0.0), np.random.default_rng(0))
    assert tuple(out[0, 0]) == (105, 100, 95)
    assert corrupt_color(rgb, np.ones(3), CameraNoiseConfig.ideal(), np.random.default_rng(0)) is rgb
    with pytest.raises(ConfigError, match="dark_dropout_prob"):
        CameraNoiseConfig(dark_dropout_prob=1.5)

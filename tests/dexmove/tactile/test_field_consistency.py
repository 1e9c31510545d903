"""The processed field V has the simulator's shape, channel order and normalisation.

The simulator (``hardware.sim.tactile_model``) gives each marker of a flat press of depth delta at
direction u the normal value ``max(0, delta - r (1 - cos theta)) / depth_scale`` and spreads the
tangential load over the markers in their (e1, e2) basis; both go through ``encode_field``. The image
pipeline must give the same normal values and shear directions for the same press.
"""

from __future__ import annotations

import numpy as np

from dexmove.tactile import Indenter, Press, ProcessorConfig, TactileProcessor
from hardware.tactile_layout import NUM_CHANNELS, NUM_MARKERS, TactileScales


def _check_ranges(V):
    assert V.shape == (NUM_MARKERS, NUM_CHANNELS)
    mag = np.linalg.norm(V[:, :2], axis=1)
    assert np.all((np.abs(mag - 1) < 1e-6) | (mag == 0))
    assert np.all((V[:, 2:] >= 0) & (V[:, 2:] <= 1))


def _processor(model, true_lut, reference_frames):
    p = TactileProcessor(true_lut, ProcessorConfig(), model)
    p.set_reference(reference_frames)
    return p


def test_normal_channel_matches_the_simulator_formula(model, renderer, true_lut, reference_frames):
    p = _processor(model, true_lut, reference_frames)
    press = Press.at(model, 0.5, 0.9, 1.2e-3, Indenter("flat"))
    out = p.process(renderer.render([press]).image)
    V, ok = out.reading.field, out.reading.marker_valid
    _check_ranges(V)
    lay = model.layout
    sim_normal = np.clip(np.maximum(0, 1.2e-3 - lay.radius_m * (1 - lay.normals @ press.direction))
                         / TactileScales().depth_scale_m, 0, 1)
    assert sim_normal.max() > 0.3 and ok.all()
    assert np.abs(V[:, 3] - sim_normal).max() <= 0.03
    assert abs(out.reading.depth_m - 1.2e-3) <= 0.05e-3


def test_shear_channels_match_the_simulator_convention(model, renderer, true_lut, reference_frames):
    p = _processor(model, true_lut, reference_frames)
    scales = TactileScales()
    press = Press.at(model, 0.5, 0.9, 0.6e-3, Indenter("flat"), (4e-4, 1e-4))
    fr = renderer.render([press])
    out = p.process(fr.image)
    V, ok = out.reading.field, out.reading.marker_valid
    _check_ranges(V)
    # same direction, in each marker's (e1, e2) basis, as the true tangential displacement
    strong = ok & (np.linalg.norm(fr.shear_m, axis=1) > 1e-4)
    assert strong.sum() >= 5
    true_dir = fr.shear_m[strong] / np.linalg.norm(fr.shear_m[strong], axis=1, keepdims=True)
    assert np.sum(V[strong, :2] * true_dir, axis=1).min() > 0.98
    # magnitude: the displacement in pole pixels over the full scale
    expect = np.clip(np.linalg.norm(fr.shear_m[strong], axis=1) * model.pole_px_per_m
                     / scales.shear_displacement_scale_px, 0, 1)
    assert np.abs(V[strong, 2] - expect).max() <= 0.03
    # normal channel against the renderer's truth at the moved markers
    assert np.abs(V[ok, 3] - fr.marker_indentation_m[ok] / scales.depth_scale_m).max() <= 0.04

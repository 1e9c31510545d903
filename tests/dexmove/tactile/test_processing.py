"""The per-finger image pipeline: known displacements and depths recovered, validity, bad frames, drift."""

from __future__ import annotations

import numpy as np
import pytest

from dexmove.tactile import BadFrameError, Indenter, Press, ProcessorConfig, TactileProcessor

from .conftest import off_marker


@pytest.fixture()
def processor(model, true_lut, reference_frames):
    p = TactileProcessor(true_lut, ProcessorConfig(), model)
    assert p.set_reference(reference_frames).all()
    return p


def _presses(model, n, seed):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        pol, az = rng.uniform(0.1, 1.0), rng.uniform(-np.pi, np.pi)
        if off_marker(model, pol, az):
            shape = ("sphere", "flat")[len(out) % 2]
            out.append(Press.at(model, pol, az, rng.uniform(2e-4, 1.6e-3), Indenter(shape),
                                tuple(rng.normal(0, 3e-4, 2))))
    return out


def test_known_displacements_and_depths_are_recovered(model, renderer, processor):
    disp_err, depth_err = [], []
    for press in _presses(model, 8, seed=1):
        fr = renderer.render([press])
        out = processor.process(fr.image)
        ok = out.reading.marker_valid
        assert ok.sum() >= 31
        disp_err.append((out.displacement_px - fr.displacement_px)[ok])
        depth_err.append(out.reading.depth_m - fr.depth_m)
        assert out.reading.in_contact
        assert np.isfinite(out.reading.contact_point).all()
        # the contact point lies on the cap, towards the press
        assert np.dot(out.reading.contact_point / model.config.radius_m, press.direction) > 0.99
    e = np.concatenate(disp_err)
    assert np.abs(e).max() <= 0.2
    assert np.sqrt(np.mean(e ** 2)) <= 0.06
    assert np.sqrt(np.mean(np.square(depth_err))) <= 0.05e-3


def test_unloaded_frame_reads_zero(renderer, processor):
    r = processor.process(renderer.render().image).reading
    assert not r.in_contact and r.depth_m < 3e-5
    assert np.isnan(r.contact_point).all()
    assert np.abs(r.field).max() <= 0.05


def test_occluded_markers_are_flagged_never_invented(model, renderer, processor):
    press = Press.at(model, 0.4, 0.5, 8e-4, Indenter("flat"), (3e-4, 0))
    out = processor.process(renderer.render([press], occluded=[3, 17]).image)
    valid = out.reading.marker_valid
    assert not valid[3] and not valid[17]
    assert valid.sum() == 31
    assert np.all(out.reading.field[[3, 17]] == 0) and np.all(out.displacement_px[[3, 17]] == 0)


def test_markers_missing_from_the_reference_stay_invalid(model, true_lut, renderer):
    p = TactileProcessor(true_lut, ProcessorConfig(), model)
    found = p.set_reference([renderer.render(occluded=[8]).image])
    assert not found[8] and found.sum() == 32
    assert not p.process(renderer.render().image).reading.marker_valid[8]


@pytest.mark.parametrize("frame, match", [
    (np.zeros((240, 320), np.uint8), "320x240 px, expected 640x480"),
    (np.zeros((0, 640), np.uint8), "empty"),
    (np.zeros((480, 640), np.float32), "dtype float32, expected uint8"),
    (None, "no image"),
    (np.zeros((480, 640, 4), np.uint8), "shape"),
])
def test_bad_frames_raise_a_clear_error(processor, frame, match):
    with pytest.raises(BadFrameError, match=match):
        processor.process(frame)


def test_colour_frames_from_the_decoder_are_accepted(renderer, processor):
    img = renderer.render().image
    a = processor.process(np.repeat(img[:, :, None], 3, axis=2)).reading
    b = processor.process(img).reading
    np.testing.assert_allclose(a.field, b.field, atol=0.01)  # LK starts from the last result


def test_process_before_reference_is_refused(model, true_lut, renderer):
    with pytest.raises(RuntimeError, match="set_reference"):
        TactileProcessor(true_lut, model=model).process(renderer.render().image)


def test_farneback_path_recovers_displacements(model, true_lut, renderer, reference_frames):
    p = TactileProcessor(true_lut, ProcessorConfig(tracker="farneback"), model)
    p.set_reference(reference_frames)
    press = Press.at(model, 0.45, 2.0, 6e-4, Indenter("flat"), (3e-4, -2e-4))
    fr = renderer.render([press])
    out = p.process(fr.image)
    ok = out.reading.marker_valid
    assert np.abs(out.displacement_px - fr.displacement_px)[ok].max() <= 0.3
    assert np.abs(fr.displacement_px).max() > 2.0


def test_reference_reset_makes_the_current_state_zero(model, true_lut, renderer):
    p = TactileProcessor(true_lut, ProcessorConfig(), model)
    pressed = renderer.render([Press.at(model, 0.3, 0.0, 5e-4, Indenter("flat"), (2e-4, 0))]).image
    p.set_reference([renderer.render().image])
    assert p.process(pressed).reading.in_contact
    p.set_reference([pressed])
    r = p.process(pressed).reading
    assert not r.in_contact and np.abs(r.field[:, 2]).max() < 0.03


def test_drift_compensation_follows_slow_illumination_change(model, true_lut, renderer, reference_frames):
    brighter = [np.clip(renderer.render().image.astype(float) * 1.08, 0, 255).astype(np.uint8) for _ in range(4)]
    fixed = TactileProcessor(true_lut, ProcessorConfig(), model)
    fixed.set_reference(reference_frames)
    follow = TactileProcessor(true_lut, ProcessorConfig(drift_rate=0.5, drift_every=2), model)
    follow.set_reference(reference_frames)
    for i in range(16):
        g_fixed = fixed.process(brighter[i % 4]).reading.depth_m
        g_follow = follow.process(brighter[i % 4]).reading.depth_m
    assert g_fixed > 3e-5  # the uncompensated sensor reads the LEDs' drift as a press
    assert g_follow < 0.3 * g_fixed


def test_four_fingers_side_by_side_read_exactly_what_one_after_another_reads(model, true_lut, renderer,
                                                                              reference_frames):
    from hardware.tactile_vision import TactileBank

    frames = [[renderer.render([p]).image for p in _presses(model, 4, seed)] for seed in (3, 4)]

    def fresh():
        ps = [TactileProcessor(true_lut, ProcessorConfig(drift_rate=0.1, drift_every=1), model) for _ in range(4)]
        for p in ps:
            p.set_reference(reference_frames)
        return ps

    one, side = fresh(), fresh()
    with TactileBank(side, threads=2) as bank:
        for rnd in frames:
            expect = [p.process(f) for p, f in zip(one, rnd, strict=True)]
            got = bank.process(rnd)
            for e, g in zip(expect, got, strict=True):
                np.testing.assert_array_equal(e.reading.field, g.reading.field)
                assert e.reading.depth_m == g.reading.depth_m
        assert bank.process([None, frames[0][1], None, None])[0::2] == [None, None]  # no new frame: nothing
        with pytest.raises(ValueError, match="3 frames for 4 fingers"):
            bank.process(frames[0][:3])


def test_four_fingers_in_worker_processes_read_exactly_what_one_after_another_reads(model, true_lut, renderer,
                                                                                    reference_frames):
    from hardware.errors import DeviceError
    from hardware.tactile_vision import BadFrameError, make_bank

    frames = [[renderer.render([p]).image for p in _presses(model, 4, seed)] for seed in (5, 6)]
    cfg = ProcessorConfig(drift_rate=0.1, drift_every=1)  # state carried between frames: drift
    one = [TactileProcessor(true_lut, cfg, model) for _ in range(4)]
    for p in one:
        p.set_reference(reference_frames)
    bank = make_bank([TactileProcessor(true_lut, cfg, model) for _ in range(4)], workers=2, parallel="processes")
    with bank:
        found = [bank.set_reference(i, reference_frames) for i in range(4)]
        assert all(np.array_equal(f, one[0].reference_found) for f in found)
        for rnd in frames:
            expect = [p.process(f) for p, f in zip(one, rnd, strict=True)]
            for e, g in zip(expect, bank.process(rnd), strict=True):
                np.testing.assert_array_equal(e.reading.field, g.reading.field)
                np.testing.assert_array_equal(e.marker_px, g.marker_px)
                assert e.reading.depth_m == g.reading.depth_m
        got = bank.process([None, frames[0][1], None, None])
        assert got[0::2] == [None, None] and got[1] is not None and got[3] is None
        with pytest.raises(BadFrameError, match="finger 2"):
            bank.process([None, None, np.zeros((10, 10), np.uint8), None])
        with pytest.raises(ValueError, match="3 frames for 4 fingers"):
            bank.process(frames[0][:3])
    with pytest.raises(DeviceError, match="closed"):
        bank.process(frames[0])
    with pytest.raises(ValueError, match="workers"):
        make_bank(one, workers=5, parallel="processes")
    with pytest.raises(ValueError, match="parallel"):
        make_bank(one, parallel="fibres")

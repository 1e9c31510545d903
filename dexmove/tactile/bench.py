"""``dexmove bench tactile``: speed and accuracy of the tactile pipeline on synthetic frames with ground truth.

A depth table is calibrated from rendered 2 mm sphere presses (the real calibration routine), then a
separate set of presses (2 mm sphere and flat indenters, random centres, depths and shear) is processed
by the sparse-LK pipeline and by the Farneback pipeline. Speed is measured on one thread
(``cv2.setNumThreads(1)``: one core per sensor stream).

* ``marker_err_px`` - RMS error of the valid markers' image displacement (px);
* ``depth_err_mm`` - RMS error of G over presses centred between markers (a press centred under a
  painted marker cannot be seen: ``depth_err_all_mm`` includes those too);
* ``frames_per_s`` / ``farneback_frames_per_s`` - whole pipeline, frame in, reading out, per wall-clock
  second; ``frames_per_cpu_s`` per second of this process's CPU time (what the figure would be on an
  idle core; on a shared machine compare with ``load_avg_1min``);
* ``four_finger_frames_per_s`` - the headline: frames per wall-clock second of the four fingers the way
  the USB tactile driver processes them by default (``four_finger_parallel``: ``serial``, one after
  another, ``threads: 1``), the figure to hold against 4 x 120 fps; ``four_finger_serial_frames_per_s``
  the same figure, ``four_finger_threads_frames_per_s`` on a pool of ``four_finger_threads`` threads
  (``parallel: threads``), ``four_finger_processes_frames_per_s`` on ``four_finger_processes`` worker
  processes (``parallel: processes``), one per core, at most four.
"""

from __future__ import annotations

import os
import time

import cv2
import numpy as np

from hardware.tactile_vision import (
    Parallel,
    ProcessorConfig,
    SensorModel,
    TactileProcessor,
    make_bank,
)

from .calibration import calibrate_lut
from .renderer import Indenter, Press, SensorRenderer


def synthetic_presses(renderer: SensorRenderer, n: int, seed: int, max_depth_m: float = 1.8e-3):
    """``n`` rendered frames of random presses: list of (RenderedFrame, centre pixel (2,))."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        shape = "sphere" if i % 2 == 0 else "flat"
        press = Press.at(renderer.model, rng.uniform(0.0, 1.0), rng.uniform(-np.pi, np.pi),
                         rng.uniform(0.2e-3, max_depth_m), Indenter(shape), tuple(rng.normal(0.0, 3e-4, 2)))
        out.append((renderer.render([press]), renderer.model.project(press.direction)))
    return out


def calibrated_lut(renderer: SensorRenderer, seed: int = 0, num_presses: int = 24):
    rng = np.random.default_rng(seed)
    refs = [renderer.render().image for _ in range(8)]
    presses = []
    for d in np.linspace(0.15e-3, 2.0e-3, num_presses):
        p = Press.at(renderer.model, rng.uniform(0.0, 0.9), rng.uniform(-np.pi, np.pi), float(d))
        presses.append((renderer.render([p]).image, float(d)))
    return calibrate_lut(refs, presses, 0.002, renderer.model, source="synthetic calibration")


def _evaluate(proc: TactileProcessor, frames, mask_r_px: float):
    disp_err, g_err, g_err_off = [], [], []
    for fr, centre in frames:
        out = proc.process(fr.image)
        ok = out.reading.marker_valid
        disp_err.append((out.displacement_px - fr.displacement_px)[ok].ravel())
        e = out.reading.depth_m - fr.depth_m
        g_err.append(e)
        if np.linalg.norm(proc.model.marker_px - centre, axis=1).min() > mask_r_px:
            g_err_off.append(e)
    d = np.concatenate(disp_err)
    return (float(np.sqrt(np.mean(d ** 2))), float(np.max(np.abs(d))), float(np.sqrt(np.mean(np.square(g_err_off)))),
            float(np.sqrt(np.mean(np.square(g_err)))), len(g_err_off))


def _speed(proc: TactileProcessor, images, min_seconds: float) -> tuple[float, float]:
    """(frames per wall-clock second, frames per CPU second of this process)."""
    n, t0, c0 = 0, time.perf_counter(), time.process_time()
    while True:
        for img in images:
            proc.process(img)
        n += len(images)
        dt = time.perf_counter() - t0
        if dt >= min_seconds:
            return n / dt, n / max(time.process_time() - c0, 1e-9)


def _bank_speed(lut, model, reference, images, min_seconds: float, workers: int,
                parallel: Parallel = "threads") -> float:
    """Frames per wall-clock second of four fingers processed side by side (:func:`make_bank`), the
    worker processes' start not timed."""
    procs = [TactileProcessor(lut, ProcessorConfig(), model) for _ in range(4)]
    rounds = [images[i:i + 4] for i in range(0, len(images) - 3, 4)]
    with make_bank(procs, workers, parallel) as bank:
        for i in range(len(procs)):
            bank.set_reference(i, reference)
        bank.process(rounds[0])  # warm-up
        n, t0 = 0, time.perf_counter()
        while True:
            for frames in rounds:
                bank.process(frames)
            n += 4 * len(rounds)
            dt = time.perf_counter() - t0
            if dt >= min_seconds:
                return n / dt


def bench_tactile(num_frames: int = 60, seconds: float = 2.0, seed: int = 0, calib_presses: int = 24) -> dict:
    """The benchmark's figures (see the module docstring)."""
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        model = SensorModel()
        renderer = SensorRenderer(model, seed=seed)
        lut = calibrated_lut(renderer, seed, calib_presses)
        reference = [renderer.render().image for _ in range(16)]
        frames = synthetic_presses(renderer, num_frames, seed + 1)
        images = [f.image for f, _ in frames]
        # a press centred within a marker's masked disk (imaged radius + margin) is hidden by the paint
        mask_r = model.focal_px * model.config.marker_radius_m / model.config.radius_m * 1.3 + 2.5
        res = {}
        for name in ("lk", "farneback"):
            proc = TactileProcessor(lut, ProcessorConfig(tracker=name), model)
            proc.set_reference(reference)
            rms, worst, g_off, g_all, n_off = _evaluate(proc, frames, mask_r)
            proc.set_reference(reference)
            fps = _speed(proc, images, seconds if name == "lk" else seconds / 2)
            res[name] = (fps, rms, worst, g_off, g_all, n_off)
        lk, fb = res["lk"], res["farneback"]
        workers = min(4, os.cpu_count() or 1)  # one per core, at most one per finger
        side_by_side = {way: _bank_speed(lut, model, reference, images, seconds, workers, way)
                        for way in ("processes", "threads")}
        serial_fps = _bank_speed(lut, model, reference, images, seconds / 2, 1, "threads")
        load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
        return {
            "frames_per_s": round(lk[0][0], 1), "marker_err_px": round(lk[1], 4), "depth_err_mm": round(lk[3] * 1e3, 4),
            "farneback_frames_per_s": round(fb[0][0], 1), "farneback_marker_err_px": round(fb[1], 4),
            "farneback_depth_err_mm": round(fb[3] * 1e3, 4),
            "marker_err_max_px": round(lk[2], 4), "farneback_marker_err_max_px": round(fb[2], 4),
            "depth_err_all_mm": round(lk[4] * 1e3, 4), "presses": num_frames, "presses_between_markers": lk[5],
            "frames_per_cpu_s": round(lk[0][1], 1), "farneback_frames_per_cpu_s": round(fb[0][1], 1),
            "four_finger_frames_per_s": round(serial_fps, 1),
            "four_finger_parallel": "serial",
            "four_finger_processes_frames_per_s": round(side_by_side["processes"], 1), "four_finger_processes": workers,
            "four_finger_threads_frames_per_s": round(side_by_side["threads"], 1), "four_finger_threads": workers,
            "four_finger_serial_frames_per_s": round(serial_fps, 1),
            "load_avg_1min": round(load, 2), "threads": 1,
            "resolution": [model.config.width_px, model.config.height_px],
        }
    finally:
        cv2.setNumThreads(threads)

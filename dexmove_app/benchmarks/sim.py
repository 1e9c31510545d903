"""``dexmove bench sim``: simulator throughput on this machine (numbers, never assertions)."""

from __future__ import annotations

import time

import numpy as np

from hardware.scene.schema import Scene

REPEATS = 3
"""Physics is timed in this many equal chunks; the median rate is reported."""


def bench_sim(scene: Scene, seconds: float = 5.0, camera_frames: int = 5, seed: int = 0) -> dict:
    """Measure physics alone, physics + tactile + object tracking at the control rate, and camera fps.

    Returns ``physics_steps_per_s`` (median of :data:`REPEATS` chunks), ``realtime_factor`` (physics
    alone, hand still), ``realtime_factor_with_sensors`` (tactile and tracker read every 1/30 s, hand moving),
    ``camera_fps`` (per camera: colour + depth + segmentation), and the setup.
    """
    from hardware.sim import build_sim  # lazy: the simulator loads only when something is simulated

    world, rig = build_sim(scene, seed=seed, cameras=camera_frames > 0)
    world.advance(0.2)  # settle
    n = max(3, int(round(seconds / world.timestep_s)))
    chunk = n // REPEATS
    rates = []
    for _ in range(REPEATS):  # the median of a few runs is robust to a noisy (shared, virtual) machine
        t0 = time.perf_counter()
        world.step(chunk)
        rates.append(chunk / (time.perf_counter() - t0))
    physics_sps = float(np.median(rates))

    world.reset(seed)
    rng = np.random.default_rng(seed)
    periods = int(round(seconds * world.config.control_hz))
    with rig:
        base = rig.arm.read_state().wrist_pose
        t0 = time.perf_counter()
        for k in range(periods):
            if k % 10 == 0:
                lo, hi = rig.hand.lower_rad, rig.hand.upper_rad
                rig.hand.command_positions(lo + (hi - lo) * rng.uniform(0.2, 0.6, 16))
                rig.arm.command_wrist_pose(type(base)(base.position + rng.uniform(-0.03, 0.03, 3), base.quat))
            rig.clock.sleep(1.0 / world.config.control_hz)
            rig.tactile.read()
            rig.tracker.read()
        wall_sensors = time.perf_counter() - t0
        fps = {}
        for name, cam in rig.cameras.items():
            cam.capture()  # warm-up (context creation)
            t0 = time.perf_counter()
            for _ in range(camera_frames):
                cam.capture()
            fps[name] = camera_frames / (time.perf_counter() - t0)
    return {
        "scene": scene.name,
        "timestep_ms": world.timestep_s * 1e3,
        "control_hz": world.config.control_hz,
        "physics_steps_per_s": round(physics_sps, 1),
        "realtime_factor": round(physics_sps * world.timestep_s, 2),
        "realtime_factor_with_sensors": round(periods / world.config.control_hz / wall_sensors, 2),
        "camera_fps": {k: round(v, 2) for k, v in fps.items()},
        "camera_resolution": [world.config.camera_width, world.config.camera_height],
    }

"""``dexmove bench sim``: simulator throughput on this machine (numbers, never assertions)."""

from __future__ import annotations

import time

import numpy as np

from hardware.scene.schema import Scene

REPEATS = 3
"""Physics is timed in this many equal chunks; the median rate is reported."""


def _rates(world, rig, seconds: float, seed: int) -> tuple[float, float]:
    """(physics steps/s with the hand still, real-time factor with tactile + tracker at 30 Hz and the
    wrist and hand moving)."""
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
    return physics_sps, periods / world.config.control_hz / (time.perf_counter() - t0)


def bench_sim(scene: Scene, seconds: float = 5.0, camera_frames: int = 5, seed: int = 0) -> dict:
    """Measure physics alone, physics + tactile + object tracking at the control rate, and camera fps,
    on the floating wrist; then the same two rates with the hand on the FR3 (``arm``).

    Returns ``physics_steps_per_s`` (median of :data:`REPEATS` chunks), ``realtime_factor`` (physics
    alone, hand still), ``realtime_factor_with_sensors`` (tactile and tracker read every 1/30 s, hand and
    wrist moving), ``camera_fps`` (per camera: colour + depth + segmentation), the setup, and ``arm``:
    ``{"arm_dof", "physics_steps_per_s", "realtime_factor", "realtime_factor_with_sensors"}`` on the FR3
    (its servo IK included).
    """
    from hardware.sim import (  # lazy: the simulator loads only when something is simulated
        WorldConfig,
        build_sim,
    )

    world, rig = build_sim(scene, seed=seed, cameras=camera_frames > 0)
    with rig:
        physics_sps, rtf_sensors = _rates(world, rig, seconds, seed)
        fps = {}
        for name, cam in rig.cameras.items():
            cam.capture()  # warm-up (context creation)
            t0 = time.perf_counter()
            for _ in range(camera_frames):
                cam.capture()
            fps[name] = camera_frames / (time.perf_counter() - t0)
    arm_world, arm_rig = build_sim(scene, WorldConfig(arm="fr3"), seed=seed, cameras=False)
    with arm_rig:
        arm_sps, arm_rtf_sensors = _rates(arm_world, arm_rig, seconds, seed)
    return {
        "scene": scene.name,
        "timestep_ms": world.timestep_s * 1e3,
        "control_hz": world.config.control_hz,
        "physics_steps_per_s": round(physics_sps, 1),
        "realtime_factor": round(physics_sps * world.timestep_s, 2),
        "realtime_factor_with_sensors": round(rtf_sensors, 2),
        "camera_fps": {k: round(v, 2) for k, v in fps.items()},
        "camera_resolution": [world.config.camera_width, world.config.camera_height],
        "arm": {
            "arm": "fr3", "arm_dof": len(arm_world.arm_servo.qadr),
            "physics_steps_per_s": round(arm_sps, 1),
            "realtime_factor": round(arm_sps * arm_world.timestep_s, 2),
            "realtime_factor_with_sensors": round(arm_rtf_sensors, 2),
        },
    }

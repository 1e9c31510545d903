"""Simulated demonstrations (``dexmove record demo --sim``): the scripted expert pushes scene objects in
the MuJoCo world while the simulated tactile fingertips, tracker, arm and hand are recorded at 30 FPS.

Work unit ``u`` resets the world, draws its push from ``numpy.random.default_rng([seed, u])``
(:func:`~.expert.sample_push`), records the push and stores it as a ``sim_demo`` episode. The target
pose is the pose the object reached (hindsight relabelling: the expert had no yaw goal, so the reached
pose is the demonstrated target); ``final_error[0]`` is the distance from the expert's straight-line
goal, ``final_error[1]`` the yaw the off-centre contact produced (rad, absolute). Pushes that do not
move the object at least half the planned distance, lose it, or never touch it are logged as rejected
units. The store's commit protocol makes the run crash-safe; ``resume`` skips finished units.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hardware.control import CONTROL_PERIOD_S
from hardware.errors import ConfigError
from hardware.geometry import Pose2D, Pose3D, wrap_angle
from hardware.scene.schema import Scene

from ..data import EpisodeStore
from .expert import PushPlan, push_geometry, sample_push
from .recorder import DemoRecorder

HOLD_S = 0.3
"""Recorded time after the push ends (the object settles)."""


@dataclass(frozen=True)
class SimDemoConfig:
    episodes: int = 100
    seed: int = 0
    tactile_noise_std: float = 0.0
    objects: tuple[str, ...] | None = None
    """Objects to push (None: every pushable object of the scene)."""
    flush_every: int = 8

    def producer_config(self, scene: Scene) -> dict:
        """What makes two runs the same dataset (the episode count does not: a resume may extend it)."""
        return {"producer": "dexmove record demo --sim", "version": 1, "scene": scene.name, "seed": self.seed,
                "tactile_noise_std": self.tactile_noise_std, "objects": list(self.objects or [])}


@dataclass
class SimDemoSummary:
    out: str
    episodes: int
    frames: int
    accepted_now: int
    rejected_now: int
    skipped_done: int
    wall_s: float


def _wait(rig, seconds: float) -> None:
    t_end = rig.clock.now() + seconds
    while rig.clock.now() < t_end:
        rig.clock.sleep(CONTROL_PERIOD_S)
        if not rig.arm.read_state().moving:
            break


def record_push(world, rig, recorder: DemoRecorder, plan: PushPlan, unit_id: int) -> dict:
    """Run one push; store the episode if it is a good demonstration. Returns the unit's stats."""
    scene = world.scene
    obj = scene.object(plan.object)
    base = obj.pose2d
    dx, dy, dyaw = plan.start_offset
    start_pose = Pose2D(base.x + dx, base.y + dy, base.yaw + dyaw)
    world.set_object_pose(plan.object, start_pose)
    world.advance(0.1)
    p0 = rig.tracker.read()[plan.object].pose2d
    geo = push_geometry(plan, obj.footprint(p0), p0.xy)
    rig.hand.command_positions(geo["posture"])
    world.teleport_wrist(geo["above"])
    rig.clock.sleep(0.5)
    rig.arm.command_wrist_pose(geo["start"])
    _wait(rig, 2.0)
    rig.tactile.reset_reference()
    recorder.start(plan.object)
    a, b = geo["start"].position, geo["end"].position
    n = max(2, int(np.ceil(np.linalg.norm(b - a) / (plan.speed_m_s * CONTROL_PERIOD_S))))
    for k in range(1, n + 1):
        rig.arm.command_wrist_pose(Pose3D(a + (b - a) * k / n, geo["start"].quat))
        rig.clock.sleep(CONTROL_PERIOD_S)
        recorder.capture()
    for _ in range(int(round(HOLD_S / CONTROL_PERIOD_S))):
        rig.clock.sleep(CONTROL_PERIOD_S)
        recorder.capture()
    final = rig.tracker.read()[plan.object]
    end = final.pose2d
    moved = p0.distance_to(end)
    contact_frames = recorder.contact_frames
    goal = geo["goal"]
    stats = {"object": plan.object, "moved_m": round(moved, 4), "contact_frames": contact_frames,
             "frames": recorder.num_frames}
    ok = (not final.lost) and moved >= 0.5 * plan.distance_m and contact_frames >= 5
    if not ok:
        recorder.start(plan.object)  # drop the frames
        stats["reason"] = "lost" if final.lost else ("no contact" if contact_frames < 5 else "moved too little")
        return {**stats, "accepted": False}
    yaw_turn = abs(float(wrap_angle(end.yaw - p0.yaw)))
    err = float(np.hypot(end.x - goal.x, end.y - goal.y))
    recorder.finish(end, unit_id, (err, yaw_turn), True, {"plan": plan.to_dict(), "seed_unit": unit_id})
    return {**stats, "accepted": True}


def record_sim_demos(out: str | Path, scene: Scene, config: SimDemoConfig | None = None, resume: bool = False,
                     on_unit: Callable[[int, dict], None] | None = None) -> SimDemoSummary:
    """Record ``config.episodes`` work units of simulated demonstrations into the store at ``out``."""

    from hardware.sim import (  # lazy: the simulator loads only when something is simulated
        SimRigSettings,
        build_sim_rig,
    )

    cfg = config or SimDemoConfig()
    if cfg.episodes < 1:
        raise ConfigError(f"record demo: --episodes must be >= 1, got {cfg.episodes}")
    if cfg.objects:
        unknown = [o for o in cfg.objects if o not in [x.name for x in scene.objects]]
        if unknown:
            raise ConfigError(f"record demo: unknown objects {unknown}; scene {scene.name!r} has "
                              f"{[x.name for x in scene.objects]}")
    t0 = time.perf_counter()
    store = EpisodeStore.create(out, cfg.producer_config(scene), flush_every=cfg.flush_every, exist_ok=resume)
    done = store.done_units()
    world, rig = build_sim_rig(SimRigSettings(seed=cfg.seed, perception="model",  # scripted: nothing perceives
                                              tactile_noise_std=cfg.tactile_noise_std), scene)
    recorder = DemoRecorder(store, "sim_demo", rig.tactile, rig.tracker, rig.arm, rig.hand)
    accepted = rejected = skipped = 0
    with store, rig:  # the store is flushed on every way out (Ctrl-C included): no recorded episode is lost
        for unit in range(cfg.episodes):
            if unit in done:
                skipped += 1
                continue
            world.reset(seed=cfg.seed)
            rng = np.random.default_rng([cfg.seed, unit])
            plan = sample_push(scene, rng, cfg.objects)
            stats = record_push(world, rig, recorder, plan, unit)
            if stats["accepted"]:
                accepted += 1
            else:
                rejected += 1
                store.mark_unit(unit, False, stats)
            if on_unit is not None:
                on_unit(unit, stats)
    return SimDemoSummary(str(out), store.num_episodes, store.num_frames, accepted, rejected, skipped,
                          round(time.perf_counter() - t0, 2))

"""A work unit: ``(seed, unit_id)`` -> one object instance -> episodes, with per-stage statistics.

All randomness of a unit comes from ``np.random.default_rng([seed, unit_id])``, so a unit's episodes
do not depend on which worker or backend runs it, nor on the other units. The expensive stages are
amortised over many episodes: one world and one set of contacts per instance, one direction test per
contact, then ``targets_per_contact x force_draws`` planned and replayed episodes per contact.
"""

from __future__ import annotations

import time
from collections import defaultdict
from dataclasses import dataclass, field

import mujoco
import numpy as np

from hardware.arm_reach import ArmReach
from hardware.geometry import mat_to_rot6d, quat_to_mat, rot_z
from hardware.sim.config import WorldConfig

from ..data.schema import POINT_CLOUD_SIZE
from ..data.store import Episode
from ..hand_model.ik import HandIK
from .camera_cloud import CameraClouds
from .config import SynthConfig
from .contact import Contact, establish_contacts
from .directions import feasible_directions
from .instances import TABLE_SIZE_M, ObjectInstance, draw_instance
from .replay import replay
from .simulation import UnitWorld
from .trajectory import Target, arm_can_follow, plan_episode, sample_target, within_limits

STAGES = ("instance", "contact", "directions", "plan", "replay")


@dataclass
class UnitResult:
    unit_id: int
    episodes: list[Episode]
    stats: dict = field(default_factory=dict)
    """Counts per stage (deterministic) and ``seconds`` per stage (wall time) plus ``seconds.cpu`` (the
    unit's CPU time), which are not deterministic."""


_IK: HandIK | None = None


def _ik() -> HandIK:
    """The worker's IK solver (built once per process)."""
    global _IK
    if _IK is None:
        _IK = HandIK()
    return _IK


_REACH: ArmReach | None = None


def _arm_reach() -> ArmReach:
    """The worker's FR3 reachability check (the simulated rig's default arm, rest posture at its home wrist
    pose; built once per process)."""
    global _REACH
    if _REACH is None:
        world = WorldConfig()
        _REACH = ArmReach(world.fr3_at_rest(TABLE_SIZE_M)[0], world.arm_reach)
    return _REACH


def point_cloud(rng: np.random.Generator, inst: ObjectInstance, target: Target) -> np.ndarray:
    """(N, 3) object surface points in the table frame at the episode's start pose (D)."""
    pts = inst.geometry.sample_surface(rng, POINT_CLOUD_SIZE)
    start = target.start(inst)
    return (pts @ rot_z(start.yaw).T + np.array([start.x, start.y, inst.rest_z_m])).astype(np.float32)


def _contact_hand(plan_qpos0: np.ndarray) -> np.ndarray:
    rot = mat_to_rot6d(quat_to_mat(plan_qpos0[3:7]))
    return np.concatenate([plan_qpos0[7:], rot, plan_qpos0[:3]]).astype(np.float32)


def run_unit(seed: int, unit_id: int, config: SynthConfig) -> UnitResult:
    """Every episode of one unit (accepted ones; rejected ones too with ``config.keep_rejected``)."""
    rng = np.random.default_rng([int(seed), int(unit_id)])
    secs: dict[str, float] = defaultdict(float)
    counts: dict[str, int] = defaultdict(int)
    cpu0 = time.process_time()
    t0 = time.perf_counter()
    inst = draw_instance(rng, config.objects, seed)
    uw = UnitWorld(inst)
    ik = _ik()
    reach = _arm_reach() if config.arm_reach else None
    cameras = CameraClouds(uw) if config.camera_clouds else None
    secs["instance"] += time.perf_counter() - t0

    t0 = time.perf_counter()
    contacts, cstats = establish_contacts(rng, inst, uw, ik, config.contact)
    secs["contact"] += time.perf_counter() - t0
    counts.update({f"contact_{k}": v for k, v in cstats.as_dict().items()})
    episodes: list[Episode] = []
    for ci, contact in enumerate(contacts):
        t0 = time.perf_counter()
        dirs, tested = feasible_directions(rng, uw, inst, contact, config.directions)
        secs["directions"] += time.perf_counter() - t0
        counts["directions_tested"] += tested
        counts["directions_feasible"] += len(dirs)
        if dirs:
            counts["contacts_with_directions"] += 1
        else:
            continue
        for ti in range(config.targets.targets_per_contact):
            target = sample_target(rng, inst, dirs, config.targets)
            counts["targets_sampled"] += 1
            if target is None:
                counts["targets_off_table"] += 1
                continue
            goal = target.goal(inst)
            cloud = point_cloud(rng, inst, target)
            cam_cloud: list[np.ndarray | None] = []  # rendered for the target's first kept episode only
            for fi in range(config.targets.force_draws):
                t0 = time.perf_counter()
                plan = plan_episode(rng, inst, contact, target, ik, config.targets, config.ik, config.wrist_only)
                secs["plan"] += time.perf_counter() - t0
                counts["plans"] += 1
                if plan.ik_error_m > config.ik.tol_m and not config.wrist_only:
                    counts["plans_ik_miss"] += 1
                    continue
                if not within_limits(plan.qpos, uw.world.config.workspace, uw.world.config.arm_limits):
                    counts["plans_workspace"] += 1
                    continue
                if reach is not None and not arm_can_follow(plan.qpos, reach):
                    counts["plans_arm_reach"] += 1
                    continue
                t0 = time.perf_counter()
                rep = replay(uw, plan, goal, config.replay, allow_abort=not config.keep_rejected)
                secs["replay"] += time.perf_counter() - t0
                counts["replayed"] += 1
                if rep is None:
                    counts["replay_aborted"] += 1
                    continue
                counts[f"replay_{rep.reason}"] += 1
                if not (rep.success or config.keep_rejected):
                    continue
                if cameras is not None and not cam_cloud:  # its own stream: the other draws stay as they are
                    t0 = time.perf_counter()
                    cam_cloud.append(cameras.cloud(target.start(inst),
                                                   np.random.default_rng([int(seed), int(unit_id), 17, ci, ti])))
                    secs["camera_cloud"] += time.perf_counter() - t0
                    counts["camera_clouds_missing"] += cam_cloud[0] is None
                episodes.append(_episode(seed, unit_id, inst, contact, ci, target, ti, fi, plan, rep, goal, cloud,
                                         config, cam_cloud[0] if cam_cloud else None))
    if cameras is not None:
        cameras.close()
    counts["episodes"] = len(episodes)
    counts["accepted"] = sum(bool(e.arrays["success"]) for e in episodes)
    stats = {"object": inst.obj.name, "source": inst.source, **dict(counts),
             "seconds": {**{k: round(v, 4) for k, v in secs.items()}, "cpu": round(time.process_time() - cpu0, 4)}}
    return UnitResult(unit_id, episodes, stats)


def _episode(seed, unit_id, inst: ObjectInstance, contact: Contact, ci, target: Target, ti, fi, plan, rep, goal,
             cloud, config: SynthConfig, cam_cloud: np.ndarray | None = None) -> Episode:
    start = target.start(inst)
    arrays = dict(rep.arrays)
    arrays.update({
        "a_hand_plan": plan.a_hand(), "wrist_pos_plan": plan.wrist_pos(), "wrist_rot6d_plan": plan.wrist_rot6d(),
        "obj_pose_plan": plan.obj_path, "tip_pos_plan": plan.tips, "force_plan": plan.force,
        "target": np.array([goal.x, goal.y, goal.yaw]), "obj_init": np.array([start.x, start.y, start.yaw]),
        "contact_hand": _contact_hand(plan.qpos[0]), "point_cloud": cloud, "final_error": rep.final_error,
        "success": np.bool_(rep.success), "unit_id": np.int64(unit_id),
    })
    if cam_cloud is not None:
        arrays["point_cloud_camera"] = cam_cloud
    meta = {
        "seed": int(seed), "unit_id": int(unit_id), "contact_index": ci, "target_index": ti, "force_draw": fi,
        "object": inst.meta(), "wrist_only": config.wrist_only, "mujoco_version": mujoco.__version__,
        "fingers_in_contact": contact.touching.astype(int).tolist(),
        "distance_m": round(target.distance_m, 5), "yaw_change_rad": round(target.yaw_change_rad, 5),
        "replay": rep.reason, "ik_error_m": round(plan.ik_error_m, 6), "camera_cloud": cam_cloud is not None,
    }
    return Episode("synthesis", arrays, meta)

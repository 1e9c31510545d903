"""``dexmove bench perception``: object point-cloud latency on the simulated rig (median of repeats), with the
rig's default (realistic) camera errors."""

from __future__ import annotations

import statistics
import time
from typing import Any

import numpy as np

from dexmove.perception.cloud import ObjectCloudConfig, capture_views, object_point_cloud, perceive_object
from dexmove.perception.masks import SegmentationMasks
from hardware.geometry import Pose3D
from hardware.sim import SimRigSettings, build_sim_rig

__all__ = ["bench_perception"]


def bench_perception(objects: list[str], repeats: int = 3, config: ObjectCloudConfig | None = None) -> dict[str, Any]:
    """Per object (median of ``repeats``): ``perception_ms``, one call of what the skill runs
    (:func:`~dexmove.perception.perceive_object`: the three cameras read around the object, fused), and
    the median over the objects; and, on whole frames, the seconds to capture the three cameras
    (``capture_s``) and to run the cloud pipeline (``cloud_s``)."""
    world, rig = build_sim_rig(SimRigSettings())
    out: dict[str, Any] = {"objects": {}}
    with rig:
        pose = rig.arm.read_state().wrist_pose
        rig.arm.command_wrist_pose(Pose3D(np.array([-0.55, 0.0, 0.5]), pose.quat))  # out of the cameras' way
        rig.clock.sleep(1.5)
        capture_views(rig.cameras)  # warm-up: renderer and open3d
        for name in objects:
            cap, cloud, total, whole, n = [], [], [], [], 0
            for _ in range(repeats):
                t0 = time.perf_counter()
                frames = capture_views(rig.cameras)
                t1 = time.perf_counter()
                c = object_point_cloud(frames, name, SegmentationMasks(), config)
                t2 = time.perf_counter()
                perceive_object(rig, name, config=config)
                t3 = time.perf_counter()
                cap.append(t1 - t0)
                cloud.append(t2 - t1)
                whole.append(t2 - t0)
                total.append(t3 - t2)
                n = c.counts["outliers"]
            out["objects"][name] = {"capture_s": round(statistics.median(cap), 4),
                                    "cloud_s": round(statistics.median(cloud), 4),
                                    "whole_frames_ms": round(1e3 * statistics.median(whole), 1),
                                    "perception_ms": round(1e3 * statistics.median(total), 1),
                                    "points_before_sampling": n}
        per = [o["perception_ms"] for o in out["objects"].values()]  # one call: three views, fused, the cloud
        out["perception_ms"] = round(statistics.median(per), 1) if per else None
        out["cameras"] = {k: [c.intrinsics.width, c.intrinsics.height] for k, c in rig.cameras.items()}
    return out

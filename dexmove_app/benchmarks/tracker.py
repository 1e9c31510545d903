"""``dexmove bench tracker``: the simulated ArUco tracker model against the real ArUco driver on rendered
markers, with the hand in the way.

The world is built twice over the same scene: once plain (what the benchmarks run, with
:class:`~hardware.sim.tracker_model.ArucoModel`) and once with the model's markers textured on the objects
(:mod:`hardware.sim.markers`), where the rig's :class:`~hardware.drivers.aruco.ArucoTracker` detects
them in the three cameras' colour frames. For seeded hand poses over the objects (from touching height
to clear above), both say per object whether it is seen and where; the benchmark reports how often
they agree on "lost", their pose errors against the truth, and the time of a read.
"""

from __future__ import annotations

import math
import statistics
import time
from typing import Any

import numpy as np

from hardware.drivers.aruco import ArucoTracker, ArucoTrackerConfig, MarkerSpec
from hardware.geometry import Pose3D, wrap_angle
from hardware.scene import Scene, load_scene, resolve_scene
from hardware.sim import CameraNoiseConfig, SimClock, SimWorld, sim_cameras
from hardware.sim.markers import MarkedWorldConfig, MarkerLayout, MarkerPlacement
from hardware.sim.tracker_model import ArucoModel, ArucoModelConfig, Marker

__all__ = ["bench_tracker", "marker_layout"]


def marker_layout(markers: dict[str, tuple[Marker, ...]]) -> MarkerLayout:
    """The tracker model's markers as textured placements, ids 0, 1, ... in object order."""
    placements, k = [], 0
    for name, mks in markers.items():
        for mk in mks:
            placements.append(MarkerPlacement(name, k, mk.side_m, mk.pose))
            k += 1
    return MarkerLayout(tuple(placements))


def _hand_poses(world: SimWorld, count: int, seed: int) -> list[Pose3D]:
    """Seeded wrist poses (home orientation) over random objects, 2-25 cm above their tops, up to 6 cm off
    their centres; the first is the home pose (nothing in the way)."""
    rng = np.random.default_rng(seed)
    home = world.wrist_pose()
    out = [home]
    for _ in range(count - 1):
        name = world.object_names[int(rng.integers(len(world.object_names)))]
        top = world.object_pose(name).position[2] + world.scene.object(name).local_bounds()[1][2]
        p = world.object_pose(name).position.copy()
        p[:2] += rng.uniform(-0.06, 0.06, 2)
        p[2] = top + rng.uniform(0.02, 0.25) + 0.05
        out.append(Pose3D(p, home.quat))
    return out


def _errors(est: Pose3D, true: Pose3D) -> tuple[float, float]:
    return float(np.linalg.norm(est.position[:2] - true.position[:2])), abs(float(wrap_angle(est.yaw - true.yaw)))


def bench_tracker(poses: int = 24, seed: int = 0, scene: Scene | None = None) -> dict[str, Any]:
    """``poses`` seeded hand poses (see :func:`_hand_poses`): per object and pose, lost or seen by the model
    and by the real driver; ``agreement`` (share of object-pose pairs where both agree), ``model_only`` /
    ``driver_only`` (seen by one of them only), each one's ``seen_rate``, position (mm) and yaw (deg) RMS
    errors against the truth where seen, and ``model_ms`` / ``driver_ms`` per read (all objects)."""
    scene = scene or load_scene(resolve_scene(None))
    plain = SimWorld(scene)
    markers = ArucoModel(plain, ArucoModelConfig(), np.random.default_rng(seed)).markers
    layout = marker_layout(markers)
    world = SimWorld(scene, MarkedWorldConfig(markers=layout))
    model = ArucoModel(world, ArucoModelConfig(), np.random.default_rng(seed))
    cams = sim_cameras(world, CameraNoiseConfig())  # realistic colour: white balance and exposure
    specs = {n: tuple(MarkerSpec(p.marker_id, p.size_m, p.pose_in_object) for p in layout.for_object(n))
             for n in world.object_names}
    driver = ArucoTracker(list(cams.values()), ArucoTrackerConfig(
        specs, rest_heights_m={o.name: o.rest_height() for o in scene.objects}), clock=SimClock(world))
    both = model_only = driver_only = neither = 0
    err = {"model": ([], []), "driver": ([], [])}
    t_model, t_driver = [], []
    with driver:
        for pose in _hand_poses(world, poses, seed):
            world.teleport_wrist(pose)  # (forwards the model: poses and contacts are current)
            truth = world.object_poses()
            t0 = time.perf_counter()
            est = model.measure(truth)
            t1 = time.perf_counter()
            frame = driver.read()
            t2 = time.perf_counter()
            t_model.append(t1 - t0)
            t_driver.append(t2 - t1)
            for name in world.object_names:
                m_seen, d_seen = est[name] is not None, not frame[name].lost
                both += m_seen and d_seen
                model_only += m_seen and not d_seen
                driver_only += d_seen and not m_seen
                neither += not (m_seen or d_seen)
                for who, seen, p in (("model", m_seen, est[name]), ("driver", d_seen, frame[name].pose)):
                    if seen:
                        e = _errors(p, truth[name])
                        err[who][0].append(e[0])
                        err[who][1].append(e[1])
    total = both + model_only + driver_only + neither

    def rms(v: list[float], scale: float) -> float | None:
        return round(scale * math.sqrt(statistics.fmean(x * x for x in v)), 2) if v else None

    return {
        "poses": poses, "objects": len(world.object_names), "markers": len(layout.placements),
        "agreement": round((both + neither) / total, 3), "both_seen": both, "neither_seen": neither,
        "model_only": model_only, "driver_only": driver_only,
        "model_seen_rate": round((both + model_only) / total, 3),
        "driver_seen_rate": round((both + driver_only) / total, 3),
        "model_pos_rms_mm": rms(err["model"][0], 1e3), "driver_pos_rms_mm": rms(err["driver"][0], 1e3),
        "model_yaw_rms_deg": rms(err["model"][1], math.degrees(1.0)),
        "driver_yaw_rms_deg": rms(err["driver"][1], math.degrees(1.0)),
        "model_ms": round(1e3 * statistics.median(t_model), 2), "driver_ms": round(1e3 * statistics.median(t_driver), 1),
    }

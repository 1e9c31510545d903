"""Looking at a synthesis dataset: ``dexmove data info`` (counts, stage acceptance, histograms) and
``dexmove data show`` (re-simulate one episode from its stored commands and render it).

Rendering rebuilds the episode's object from its metadata, replays ``a_hand_plan`` and the planned
wrist poses open-loop exactly as the synthesis replay did (the simulator is deterministic), and films
it with a free camera looking at the object. A ``.png`` is a strip of four frames above a top-down
plot of the planned (grey) and measured (colour) object path and fingertips.
"""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path

import cv2
import numpy as np
from pydantic import TypeAdapter

from hardware.errors import ConfigError
from hardware.geometry import Pose2D, Pose3D, rot6d_to_mat

from ..data.store import EpisodeStore, object_name

HIST_BINS = {"distance_m": np.linspace(0.0, 0.5, 11), "yaw_change_deg": np.linspace(-90.0, 90.0, 13),
             "mean_force_mm": np.linspace(0.0, 4.0, 9)}


def _hist(values: np.ndarray, edges: np.ndarray) -> dict:
    counts, _ = np.histogram(np.clip(values, edges[0], edges[-1]), edges)
    return {"edges": [round(float(e), 4) for e in edges], "counts": counts.tolist()}


def dataset_info(path: str | Path) -> dict:
    """Counts, per-stage acceptance (summed over units.jsonl), size, and histograms of the stored
    episodes' commanded distance, yaw change and mean in-contact force."""
    store = EpisodeStore.open(path)
    units = store.units
    totals: Counter = Counter()
    seconds: Counter = Counter()
    for u in units:
        for k, v in u.items():
            if isinstance(v, bool) or k in ("unit_id", "stored"):
                continue
            if isinstance(v, int | float):
                totals[k] += v
        for k, v in (u.get("seconds") or {}).items():
            seconds[k] += v

    def rate(a: str, b: str) -> float | None:
        return round(totals[a] / totals[b], 4) if totals[b] else None

    n = store.num_episodes
    info: dict = {
        "path": str(path), "episodes": n, "frames": store.num_frames, "units": len(units),
        "size_bytes": store.size_bytes(), "config_hash": store.attrs.get("config_hash"),
        "bytes_per_1000_episodes": int(store.size_bytes() / n * 1000) if n else None,
        "stages": {
            "contact_valid_rate": rate("contact_valid", "contact_candidates"),
            "direction_feasible_rate": rate("directions_feasible", "directions_tested"),
            "plan_ok_rate": round(totals["replayed"] / totals["plans"], 4) if totals["plans"] else None,
            "replay_success_rate": rate("replay_ok", "replayed"),
            "counts": dict(sorted(totals.items())),
        },
        "stage_seconds": {k: round(v, 2) for k, v in sorted(seconds.items())},
    }
    if n:
        target = store.episode_array("target")
        init = store.episode_array("obj_init")
        success = store.episode_array("success")
        dist = np.hypot(target[:, 0] - init[:, 0], target[:, 1] - init[:, 1])
        yaw = np.degrees(target[:, 2] - init[:, 2])
        force = store.step_slice("force", 0, store.num_frames)
        contact = store.step_slice("in_contact", 0, store.num_frames)
        ends = store.episode_ends
        starts = np.concatenate([[0], ends[:-1]])
        mean_force = np.array([
            float(force[s:e][contact[s:e]].mean()) * 1e3 if contact[s:e].any() else 0.0
            for s, e in zip(starts, ends, strict=True)
        ])
        objects = Counter(object_name(m) or "?" for m in store.metas)
        info.update({
            "success_fraction": round(float(success.mean()), 4),
            "mean_frames": round(float(np.diff(np.concatenate([[0], ends])).mean()), 1),
            "objects": dict(objects.most_common()),
            "histograms": {"distance_m": _hist(dist, HIST_BINS["distance_m"]),
                           "yaw_change_deg": _hist(yaw, HIST_BINS["yaw_change_deg"]),
                           "mean_force_mm": _hist(mean_force, HIST_BINS["mean_force_mm"])},
        })
    return info


def _episode_world(meta: dict):

    from hardware.scene.schema import (
        SceneObject,  # lazy: hardware.scene.schema takes about 0.3 s to import; only this path needs it
    )

    from .geometry import ObjectGeometry  # lazy: synthesis (MuJoCo, mink) loads only when it runs
    from .instances import ObjectInstance  # lazy: synthesis (MuJoCo, mink) loads only when it runs
    from .simulation import UnitWorld  # lazy: synthesis (MuJoCo, mink) loads only when it runs

    obj = TypeAdapter(SceneObject).validate_python(meta["object"]["object"])
    inst = ObjectInstance(obj, meta["object"]["source"], tuple(meta["object"]["scale"]),
                          math.radians(obj.pose[2]), ObjectGeometry.of(obj))
    return UnitWorld(inst)


def render_episode(path: str | Path, index: int, out: str | Path, width: int = 480, height: int = 360) -> Path:
    """Render episode ``index`` of the dataset at ``path`` to ``out`` (``.mp4``/``.avi`` video or ``.png``)."""
    import mujoco  # lazy: MuJoCo loads only where a model is built

    out = Path(out)
    suffix = out.suffix.lower()
    if suffix not in (".mp4", ".avi", ".png"):
        raise ConfigError(f"--out {out}: unsupported extension {suffix!r}; use .mp4, .avi or .png")
    store = EpisodeStore.open(path)
    ep = store.episode(index)
    uw = _episode_world(store.meta(index))
    w = uw.world
    T = ep["a_hand_plan"].shape[0]
    wrist = [Pose3D.from_rotation(rot6d_to_mat(r), p) for r, p in zip(ep["wrist_rot6d_plan"], ep["wrist_pos_plan"],
                                                                       strict=True)]
    uw.place(Pose2D(*map(float, ep["obj_init"])), wrist[0], ep["a_hand_plan"][0].astype(float))
    renderer = mujoco.Renderer(w.model, height, width)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    mid = (ep["obj_init"][:2] + ep["target"][:2]) / 2
    cam.lookat[:] = [mid[0], mid[1], 0.05]
    cam.distance, cam.azimuth, cam.elevation = 0.9, 200.0, -40.0
    frames = []
    for t in range(T):
        if t > 0:
            w.set_wrist_target(wrist[t])
            w.set_hand_targets(ep["a_hand_plan"][t].astype(float))
            w.step_control()
        renderer.update_scene(w.data, cam)
        frames.append(renderer.render().copy())
    renderer.close()
    out.parent.mkdir(parents=True, exist_ok=True)
    if suffix in (".mp4", ".avi"):
        from ..recording.video import (
            VideoRecorder,  # lazy: dexmove.recording.video takes about 0.4 s to import; only this path needs it
        )

        rec = VideoRecorder(out, 30.0, (width, height))
        for f in frames:
            rec.write(f)
        rec.close()
        return out
    strip = np.concatenate([frames[int(k)] for k in np.linspace(0, T - 1, 4)], axis=1)
    plot = _top_down(ep, strip.shape[1], height)
    cv2.imwrite(str(out), np.concatenate([strip, plot], axis=0)[..., ::-1])
    return out


def _top_down(ep: dict, width: int, height: int) -> np.ndarray:

    img = np.full((height, width, 3), 255, np.uint8)
    pts = np.concatenate([ep["obj_pose_plan"][:, :2], ep["obj_pose"][:, :2], ep["tip_pos_plan"].reshape(-1, 3)[:, :2]])
    lo, hi = pts.min(0) - 0.03, pts.max(0) + 0.03
    scale = min((width - 20) / (hi[0] - lo[0]), (height - 20) / (hi[1] - lo[1]))

    def px(xy):
        xy = np.atleast_2d(xy)
        return np.column_stack([10 + (xy[:, 0] - lo[0]) * scale, height - 10 - (xy[:, 1] - lo[1]) * scale]).astype(np.int32)

    cv2.polylines(img, [px(ep["obj_pose_plan"][:, :2])], False, (160, 160, 160), 2)
    cv2.polylines(img, [px(ep["obj_pose"][:, :2])], False, (30, 90, 220), 2)
    colours = [(220, 40, 40), (40, 160, 40), (200, 140, 20), (150, 40, 180)]
    for f in range(4):
        cv2.polylines(img, [px(ep["tip_pos_plan"][:, f, :2])], False, colours[f], 1)
    cv2.circle(img, tuple(px(ep["target"][:2])[0]), 6, (0, 0, 0), 2)
    status = "success" if bool(ep["success"]) else "failed"
    err = ep["final_error"]
    cv2.putText(img, f"{status}: error {err[0] * 100:.1f} cm, {math.degrees(float(err[1])):.1f} deg", (10, 20),
                cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1)
    return img

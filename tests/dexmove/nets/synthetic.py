"""Small synthetic episode stores for the network tests: every schema array filled with plausible,
mutually consistent values (an object slid towards its target by a hand that follows it)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dexmove.data import Episode, EpisodeStore
from dexmove.data.schema import POINT_CLOUD_SIZE, REQUIRED
from hardware.geometry import mat_to_rot6d, rot_z
from hardware.tactile_layout import marker_layout

J, F = 16, 4
_HAND_OFFSETS = np.random.default_rng(99).uniform(-0.08, 0.08, (J, 3)) + np.array([-0.1, 0.0, 0.05])
_TIP_OFFSET = np.array([-0.08, 0.0, 0.12])  # wrist in the object frame


def synthetic_episode(unit_id: int, frames: int = 24, kind: str = "synthesis", seed: int = 0) -> Episode:
    rng = np.random.default_rng([seed, unit_id])
    x0, y0, yaw0 = rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), rng.uniform(-np.pi, np.pi)
    push = rng.uniform(0.05, 0.15)
    turn = rng.uniform(-0.5, 0.5)
    heading = yaw0 + rng.uniform(-0.3, 0.3)
    s = np.linspace(0, 1, frames)[:, None]
    target = np.array([x0 + push * np.cos(heading), y0 + push * np.sin(heading), yaw0 + turn])
    obj = np.concatenate([np.array([x0, y0]) + s * (target[:2] - [x0, y0]), yaw0 + s * turn], axis=1)
    arrays: dict[str, np.ndarray] = {"obj_pose": obj}
    R = np.stack([rot_z(float(y)) for y in obj[:, 2]])
    pos_obj = np.concatenate([obj[:, :2], np.zeros((frames, 1))], axis=1)
    wrist = pos_obj + np.einsum("tij,j->ti", R, _TIP_OFFSET)
    arrays["wrist_pos"] = wrist
    arrays["wrist_rot6d"] = np.stack([mat_to_rot6d(r) for r in R])
    base = rng.uniform(0.1, 0.6, J)
    arrays["a_hand"] = base + 0.1 * np.sin(2 * np.pi * s + np.arange(J) / J)
    arrays["p_hand"] = wrist[:, None] + np.einsum("tij,kj->tki", R, _HAND_OFFSETS) * (1 + 0.05 * s[:, :, None])
    depth = 0.001 + 0.001 * s * rng.uniform(0.5, 1.5, F)
    arrays["force"] = depth
    arrays["in_contact"] = np.ones((frames, F), bool)
    arrays["contact_pos"] = np.tile(np.array([0.006, 0.0, 0.01]), (frames, F, 1))
    lay = marker_layout()
    bump = np.exp(-(lay.polar_rad - 0.5) ** 2 / 0.2)  # (33,)
    normal = np.clip(depth[:, :, None] / 0.003 * bump, 0, 1)
    shear_mag = np.clip(0.3 * normal + 0.1 * s[:, :, None], 0, 1)
    ang = heading - obj[:, 2:3, None] + lay.azimuth_rad
    arrays["tactile"] = np.stack([np.cos(ang) * np.ones_like(normal), np.sin(ang) * np.ones_like(normal),
                                  shear_mag, normal], axis=-1).astype(np.float16)
    for n in ("a_hand", "wrist_pos", "wrist_rot6d", "obj_pose"):
        arrays[f"{n}_plan"] = arrays[n]
    arrays["tip_pos_plan"] = arrays["p_hand"][:, [3, 7, 11, 15]]
    arrays["force_plan"] = depth
    arrays["target"] = target
    arrays["obj_init"] = obj[0]
    arrays["contact_hand"] = np.concatenate([arrays["a_hand"][0], arrays["wrist_rot6d"][0], wrist[0]])
    half = rng.uniform(0.03, 0.06, 3) * np.array([1, 1, 0.5])
    pts = rng.uniform(-1, 1, (POINT_CLOUD_SIZE, 3))
    face = rng.integers(0, 3, POINT_CLOUD_SIZE)
    pts[np.arange(POINT_CLOUD_SIZE), face] = np.sign(pts[np.arange(POINT_CLOUD_SIZE), face])
    pts = pts * half
    pts[:, 2] += half[2]
    arrays["point_cloud"] = pts @ rot_z(yaw0).T + np.array([x0, y0, 0.0])
    arrays["final_error"] = np.array([0.005, 0.02])
    arrays["success"] = np.bool_(True)
    arrays["unit_id"] = np.int64(unit_id)
    arrays = {k: v for k, v in arrays.items() if k in REQUIRED[kind]}
    return Episode(kind, arrays, {"seed": seed})


def make_store(path: Path, episodes: int = 12, frames: int = 24, kind: str = "synthesis", seed: int = 0,
               vary_frames: bool = True) -> Path:
    """A store of ``episodes`` synthetic episodes (lengths ``frames`` +- a few when ``vary_frames``)."""
    with EpisodeStore.create(path, {"synthetic": seed, "kind": kind}, flush_every=8) as store:
        for i in range(episodes):
            n = frames + (i % 5 - 2 if vary_frames else 0)
            store.append(synthetic_episode(i, n, kind, seed), {"ok": True})
    return Path(path)

"""A trajectory library for the open-loop baseline: successful episodes in their object's start frame.

The paper's open-loop baseline "replays a previously successful DexMove trajectory" (Sec. 5.1). In
simulation we keep a library of successful, physically validated episodes; for a new trial the one whose
target, expressed in the object's start frame, is nearest is replayed without feedback after being
moved into the new object's start frame.

Every pose is stored in the **start frame** of its episode (object (x, y, yaw) at frame 0: origin at
(x0, y0), x along yaw0, z unchanged)::

    p_c = Rz(-yaw0) (p - [x0, y0, 0]),   R_c = Rz(-yaw0) R

File: safetensors (arrays) + a JSON side file (object names, source dataset), never pickle.

Arrays: ``rel_target`` (E, 3) target (dx, dy, dyaw) in the start frame; ``contact`` (E, 25) contact hand
pose (A_hand, R_wrist rot6d, T_wrist); ``plan`` (E, T_max, 25) the planned (A_hand, R_wrist, T_wrist)
per frame, padded by repeating the last frame; ``length`` (E,) frames per episode.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from safetensors.numpy import load_file, save_file

from hardware.errors import ConfigError
from hardware.geometry import rot_z

from .schema import HAND_DIM, HAND_POS, HAND_ROT6D


def to_frame(hand: np.ndarray, origin_xy: np.ndarray, yaw: float) -> np.ndarray:
    """(..., 25) hand states from the table frame into the frame at (origin, yaw)."""
    h = np.array(hand, dtype=np.float64)
    R = rot_z(-yaw)
    r6 = h[..., HAND_ROT6D]
    h[..., HAND_ROT6D] = np.concatenate([r6[..., 0:3] @ R.T, r6[..., 3:6] @ R.T], axis=-1)
    p = h[..., HAND_POS] - np.array([origin_xy[0], origin_xy[1], 0.0])
    h[..., HAND_POS] = p @ R.T
    return h


def from_frame(hand: np.ndarray, origin_xy: np.ndarray, yaw: float) -> np.ndarray:
    """Inverse of :func:`to_frame`."""
    h = np.array(hand, dtype=np.float64)
    R = rot_z(yaw)
    r6 = h[..., HAND_ROT6D]
    h[..., HAND_ROT6D] = np.concatenate([r6[..., 0:3] @ R.T, r6[..., 3:6] @ R.T], axis=-1)
    h[..., HAND_POS] = h[..., HAND_POS] @ R.T + np.array([origin_xy[0], origin_xy[1], 0.0])
    return h


def relative_target(obj_init: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(3,) target in the start frame: rotated offset and yaw change."""
    d = rot_z(-float(obj_init[2]))[:2, :2] @ (np.asarray(target[:2]) - np.asarray(obj_init[:2]))
    return np.array([d[0], d[1], float(target[2] - obj_init[2])])


@dataclass
class TrajectoryLibrary:
    rel_target: np.ndarray
    contact: np.ndarray
    plan: np.ndarray
    length: np.ndarray
    objects: list[str]

    def __len__(self) -> int:
        return int(self.rel_target.shape[0])

    def nearest(self, rel_target: np.ndarray, object_name: str | None = None, yaw_weight_m_per_rad: float = 0.15) -> int:
        """Index of the episode whose relative target is nearest (position error plus yaw error weighted by
        ``yaw_weight_m_per_rad``); episodes of the same object are preferred when there are any."""
        d = np.linalg.norm(self.rel_target[:, :2] - rel_target[:2], axis=1)
        d = d + yaw_weight_m_per_rad * np.abs(self.rel_target[:, 2] - rel_target[2])
        if object_name is not None:
            same = np.array([o == object_name for o in self.objects])
            if same.any():
                d = np.where(same, d, np.inf)
        return int(np.argmin(d))

    def save(self, path: str | Path, source: str = "") -> None:

        path = Path(path)
        path.mkdir(parents=True, exist_ok=True)
        save_file({"rel_target": self.rel_target.astype(np.float32), "contact": self.contact.astype(np.float32),
                   "plan": self.plan.astype(np.float32), "length": self.length.astype(np.int32)},
                  str(path / "library.safetensors"))
        (path / "library.json").write_text(json.dumps({"objects": self.objects, "source": source,
                                                       "episodes": len(self)}, indent=1))

    @classmethod
    def load(cls, path: str | Path) -> TrajectoryLibrary:

        path = Path(path)
        tensors, meta = path / "library.safetensors", path / "library.json"
        if not tensors.exists() or not meta.exists():
            raise ConfigError(f"{path}: no trajectory library (library.safetensors + library.json); build it "
                              f"with `dexmove data library DATASET --out {path}`")
        try:
            arr = load_file(str(tensors))
            info = json.loads(meta.read_text())
        except Exception as e:  # noqa: BLE001 - corrupt file: say which
            raise ConfigError(f"{path}: cannot read the trajectory library: {e}") from None
        lib = cls(arr["rel_target"], arr["contact"], arr["plan"], arr["length"], list(info["objects"]))
        if lib.plan.ndim != 3 or lib.plan.shape[2] != HAND_DIM or len(lib.objects) != len(lib):
            raise ConfigError(f"{path}: trajectory library arrays have inconsistent shapes {lib.plan.shape}")
        return lib


def build_library(store, max_episodes: int = 400, max_frames: int = 240, seed: int = 0) -> TrajectoryLibrary:
    """A library from the successful episodes of an :class:`~dexmove.data.EpisodeStore` (a seeded
    subset of at most ``max_episodes``, each cut to ``max_frames``)."""
    success = store.episode_array("success")
    idx = np.flatnonzero(success)
    if len(idx) == 0:
        raise ConfigError(f"{store.path}: no successful episodes to build a trajectory library from")
    rng = np.random.default_rng(seed)
    if len(idx) > max_episodes:
        idx = np.sort(rng.choice(idx, max_episodes, replace=False))
    rel, contact, plans, lengths, names = [], [], [], [], []
    for i in idx:
        ep = store.episode(int(i), ["obj_init", "target", "contact_hand", "a_hand_plan", "wrist_rot6d_plan",
                                    "wrist_pos_plan"])
        o = ep["obj_init"].astype(float)
        plan = np.concatenate([ep["a_hand_plan"], ep["wrist_rot6d_plan"], ep["wrist_pos_plan"]], axis=1)[:max_frames]
        pad = np.repeat(plan[-1:], max_frames - plan.shape[0], axis=0)
        rel.append(relative_target(o, ep["target"].astype(float)))
        contact.append(to_frame(ep["contact_hand"], o[:2], o[2]))
        plans.append(to_frame(np.concatenate([plan, pad]), o[:2], o[2]))
        lengths.append(plan.shape[0])
        obj = store.meta(int(i)).get("object", "")
        names.append(str(obj.get("name", "")) if isinstance(obj, dict) else str(obj))
    return TrajectoryLibrary(np.stack(rel), np.stack(contact), np.stack(plans), np.array(lengths), names)

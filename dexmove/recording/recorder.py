"""Demonstration recorder (paper Sec. 3.2): tactile streams, object pose and target pose at 30 FPS.

:class:`DemoRecorder` is written against the interfaces only: every :meth:`DemoRecorder.capture` reads
the :class:`~hardware.interfaces.TactileSensor` (the four fingers' V, G and contact points) and the
:class:`~hardware.interfaces.ObjectTracker`, plus the arm and hand when the rig has them (simulated
demonstrations do; the wearable device of a human demonstration does not). :meth:`DemoRecorder.finish`
turns the buffered frames into one :class:`~dexmove.data.Episode` of kind ``sim_demo`` or
``human_demo`` (schema: :mod:`dexmove.data.schema`) and appends it to the
:class:`~dexmove.data.EpisodeStore`, whose commit protocol makes recording crash-safe (an episode
exists once its line is in ``episodes.jsonl``; a resumed recorder redoes exactly the missing work units).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from hardware.errors import ConfigError, DeviceError
from hardware.geometry import Pose2D, mat_to_rot6d, wrap_angle
from hardware.interfaces import Arm, Hand, ObjectTracker, TactileSensor

from ..data import Episode, EpisodeStore

DemoKind = Literal["sim_demo", "human_demo"]


@dataclass
class _Frames:
    tactile: list = field(default_factory=list)
    force: list = field(default_factory=list)
    in_contact: list = field(default_factory=list)
    contact_pos: list = field(default_factory=list)
    obj_pose: list = field(default_factory=list)
    a_hand: list = field(default_factory=list)
    p_hand: list = field(default_factory=list)
    wrist_pos: list = field(default_factory=list)
    wrist_rot6d: list = field(default_factory=list)
    stamps: list = field(default_factory=list)


class DemoRecorder:
    """Buffers one demonstration at a time; see the module docstring."""

    def __init__(self, store: EpisodeStore, kind: DemoKind, tactile: TactileSensor, tracker: ObjectTracker,
                 arm: Arm | None = None, hand: Hand | None = None):
        if kind not in ("sim_demo", "human_demo"):
            raise ConfigError(f"DemoRecorder: kind must be 'sim_demo' or 'human_demo', got {kind!r}")
        if kind == "sim_demo" and (arm is None or hand is None):
            raise ConfigError("DemoRecorder: a 'sim_demo' episode stores the arm and hand state; pass arm and hand")
        self.store, self.kind = store, kind
        self.tactile, self.tracker, self.arm, self.hand = tactile, tracker, arm, hand
        self._obj: str | None = None
        self._f = _Frames()

    @property
    def num_frames(self) -> int:
        return len(self._f.stamps)

    @property
    def contact_frames(self) -> int:
        """Buffered frames in which at least one finger is in contact."""
        return int(np.sum(np.any(np.asarray(self._f.in_contact, dtype=bool).reshape(-1, 4), axis=1)))

    def start(self, object_name: str) -> None:
        """Begin an episode about ``object_name`` (drops anything buffered)."""
        if object_name not in self.tracker.object_names:
            raise ConfigError(f"DemoRecorder: unknown object {object_name!r}; tracked: {list(self.tracker.object_names)}")
        self._obj = object_name
        self._f = _Frames()

    def capture(self) -> None:
        """Read every sensor once and buffer the frame (call at 30 Hz)."""
        if self._obj is None:
            raise DeviceError("DemoRecorder.capture: call start(object) first")
        f = self._f
        tf = self.tactile.read()
        obj = self.tracker.read()[self._obj]
        p = obj.pose2d
        yaw = p.yaw
        if f.obj_pose:  # unwrap against the previous frame
            prev = f.obj_pose[-1][2]
            yaw = prev + float(wrap_angle(yaw - prev))
        f.obj_pose.append((p.x, p.y, yaw))
        f.tactile.append(tf.field)
        f.force.append(tf.depth_m)
        f.in_contact.append(tf.in_contact)
        f.contact_pos.append(np.nan_to_num(tf.contact_points, nan=0.0))
        f.stamps.append(tf.stamp_s)
        if self.arm is not None:
            s = self.arm.read_state()
            f.wrist_pos.append(s.wrist_pose.position)
            f.wrist_rot6d.append(mat_to_rot6d(s.wrist_pose.rotation))
        if self.hand is not None:
            h = self.hand.read_state()
            f.a_hand.append(h.positions_rad)
            f.p_hand.append(h.joint_positions_m if h.joint_positions_m is not None else np.zeros((16, 3)))

    def finish(self, target: Pose2D, unit_id: int, final_error: tuple[float, float] = (0.0, 0.0),
               success: bool = True, meta: dict | None = None) -> int:
        """Store the buffered episode with its ``target`` pose; returns its index in the store."""
        if self._obj is None or not self._f.stamps:
            raise DeviceError("DemoRecorder.finish: no frames captured")
        f = self._f
        obj = np.asarray(f.obj_pose, dtype=float)
        tyaw = obj[0, 2] + float(wrap_angle(target.yaw - obj[0, 2]))
        arrays = {
            "tactile": np.asarray(f.tactile), "force": np.asarray(f.force), "in_contact": np.asarray(f.in_contact),
            "contact_pos": np.asarray(f.contact_pos), "obj_pose": obj,
            "target": np.array([target.x, target.y, tyaw]), "obj_init": obj[0], "unit_id": np.int64(unit_id),
            "final_error": np.asarray(final_error, dtype=float), "success": np.bool_(success),
        }
        if f.wrist_pos:
            arrays["wrist_pos"], arrays["wrist_rot6d"] = np.asarray(f.wrist_pos), np.asarray(f.wrist_rot6d)
        if f.a_hand:
            arrays["a_hand"], arrays["p_hand"] = np.asarray(f.a_hand), np.asarray(f.p_hand)
        stamps = np.asarray(f.stamps)
        info = {"object": self._obj, "duration_s": float(stamps[-1] - stamps[0]),
                "frame_hz": float((len(stamps) - 1) / max(stamps[-1] - stamps[0], 1e-9)) if len(stamps) > 1 else 0.0,
                **(meta or {})}
        index = self.store.append(Episode(self.kind, arrays, info), unit_stats={"frames": len(stamps)})
        self._obj = None
        self._f = _Frames()
        return index

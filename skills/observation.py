"""One 30 Hz observation of the rig in the dataset's vocabulary, and the rolling history the policies read.

:class:`Observer` reads the arm, hand, tactile sensors and object tracker once per control step and
returns a :class:`Observation` whose fields carry the names of the dataset's step-arrays
(:mod:`dexmove.data.schema`): ``a_hand`` (16,), ``p_hand`` (16, 3), ``wrist_pos`` (3,), ``wrist_rot6d``
(6,), ``obj_pose`` (3,) = (x, y, yaw) with yaw unwrapped over the run, ``contact_pos`` (4, 3) in fingertip
frames (zeros without contact), ``in_contact`` (4,), ``force`` (4,) indentation depth in metres and
``tactile`` (4, 33, 4); and the commands being tracked (the arm's and hand's current targets, after
clipping) as ``a_hand_cmd``, ``wrist_pos_cmd``, ``wrist_rot6d_cmd`` - in a history they carry the dataset's
names for commands, ``a_hand_plan``, ``wrist_pos_plan``, ``wrist_rot6d_plan``. Every read goes through the sensors' stale-data watchdog, and NaN data from a
sensor raises :class:`~hardware.errors.StaleSensorError`-style failures (:class:`SensorDataError`), so a
skill stops instead of acting on garbage.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from hardware.errors import DeviceError
from hardware.geometry import Pose2D, mat_to_rot6d, wrap_angle
from hardware.rig import Rig
from hardware.types import HandState, TactileFrame

STEP_FIELDS = ("a_hand", "p_hand", "wrist_pos", "wrist_rot6d", "obj_pose", "contact_pos", "in_contact", "force",
               "tactile")
COMMAND_FIELDS = {"a_hand_plan": "a_hand_cmd", "wrist_pos_plan": "wrist_pos_cmd", "wrist_rot6d_plan": "wrist_rot6d_cmd"}
"""The commands being tracked, under the dataset's names for commands (``_plan``) -> Observation fields."""


class SensorDataError(DeviceError):
    """A sensor delivered unusable data (NaN, lost object); the skill stops."""


@dataclass(frozen=True)
class Observation:
    stamp_s: float
    a_hand: np.ndarray
    p_hand: np.ndarray
    wrist_pos: np.ndarray
    wrist_rot6d: np.ndarray
    wrist_quat: np.ndarray
    obj_pose: np.ndarray
    obj_tilt_rad: float
    contact_pos: np.ndarray
    in_contact: np.ndarray
    force: np.ndarray
    tactile: np.ndarray
    object_lost: bool
    a_hand_cmd: np.ndarray
    wrist_pos_cmd: np.ndarray
    wrist_rot6d_cmd: np.ndarray

    @property
    def obj_pose2d(self) -> Pose2D:
        return Pose2D(float(self.obj_pose[0]), float(self.obj_pose[1]), float(self.obj_pose[2]))

    def arrays(self) -> dict[str, np.ndarray]:
        """This frame under the dataset's names: the step fields and the commands (:data:`COMMAND_FIELDS`)."""
        out = {k: getattr(self, k) for k in STEP_FIELDS}
        out.update({k: getattr(self, v) for k, v in COMMAND_FIELDS.items()})
        return out


@dataclass(frozen=True)
class ObjectReading:
    """The tracked object: planar pose (m, rad; yaw as tracked, in [-pi, pi]), tilt of its z axis from the
    vertical (rad) and whether the tracker lost it (the pose is then the last one seen)."""

    pose: Pose2D
    tilt_rad: float
    lost: bool


class Observer:
    """The one sensing path of the skills: every read goes through the sensors' stale-data watchdogs and
    NaN checks. :meth:`read` returns a whole :class:`Observation` (and unwraps the object's yaw across
    calls); :meth:`read_object`, :meth:`read_tactile` and :meth:`read_hand` read one sensor each.

    While the tracker has lost the object (a marker hidden by the hand), :meth:`read` *dead-reckons* its
    pose: as long as a finger touches it, the object is taken to move with the wrist (the pushes do not
    slip, by design), so its last seen planar pose follows the wrist's planar motion; without contact it
    stays where it was seen. ``object_lost`` stays True on such frames, so checks that must see the object
    (success, the lost time-out) still know."""

    def __init__(self, rig: Rig, object_name: str):
        self.rig = rig
        self.object_name = object_name
        self._last_yaw: float | None = None
        self._estimate: Pose2D | None = None
        """The object's planar pose: the tracked one, or its dead-reckoned continuation while lost."""
        self._wrist: Pose2D | None = None
        """The wrist's planar pose (x, y, yaw of its x axis) at the previous :meth:`read`."""

    def reset(self) -> None:
        self._last_yaw = None
        self._estimate = self._wrist = None

    def dead_reckon(self, obj: ObjectReading, wrist: Pose2D, in_contact: bool) -> Pose2D:
        """The tracked pose, or while lost the last estimate moved with the wrist's planar pose (m, rad) since
        the previous call when in contact (:meth:`read` calls it on every frame; a skill reading the sensors
        one at a time calls it itself)."""
        prev_wrist, self._wrist = self._wrist, wrist
        if not obj.lost or self._estimate is None:
            self._estimate = obj.pose
        elif in_contact and prev_wrist is not None:
            self._estimate = wrist.compose(prev_wrist.inverse()).compose(self._estimate)
        return self._estimate

    def read_object(self) -> ObjectReading:
        """The tracked object (through the tracker's stale-data watchdog); SensorDataError on a non-finite pose."""
        rig = self.rig
        tracked = rig.tracker.read()
        rig.tracker.check_fresh(tracked.stamp_s, rig.clock.now())
        obj = tracked[self.object_name]
        pose2d = obj.pose2d
        if not (np.isfinite(pose2d.x) and np.isfinite(pose2d.y) and np.isfinite(pose2d.yaw)):
            raise SensorDataError(f"tracker returned a non-finite pose for {self.object_name!r}; stopping")
        return ObjectReading(pose2d, obj.pose.tilt, bool(obj.lost))

    def read_tactile(self) -> TactileFrame:
        """The four fingertips (through the watchdog); SensorDataError on NaN data."""
        rig = self.rig
        tactile = rig.tactile.read()
        rig.tactile.check_fresh(tactile.stamp_s, rig.clock.now())
        if not np.all(np.isfinite(tactile.field)) or not np.all(np.isfinite(tactile.depth_m)):
            raise SensorDataError("tactile sensors returned NaN data; stopping")
        return tactile

    def read_hand(self) -> HandState:
        """The hand's joints; SensorDataError on NaN angles."""
        hand = self.rig.hand.read_state()
        if not np.all(np.isfinite(hand.positions_rad)):
            raise SensorDataError("hand returned NaN joint angles; stopping")
        return hand

    def read(self) -> Observation:
        """Everything at once: arm, hand, tactile sensors and the object (yaw unwrapped across calls)."""
        rig = self.rig
        now = rig.clock.now()
        arm = rig.arm.read_state()
        hand = self.read_hand()
        tactile = self.read_tactile()
        obj = self.read_object()
        wrist = arm.wrist_pose.to_pose2d()
        pose = self.dead_reckon(obj, wrist, bool(np.any(tactile.in_contact)))
        yaw = pose.yaw
        if self._last_yaw is not None:
            yaw = self._last_yaw + wrap_angle(yaw - self._last_yaw)
        self._last_yaw = yaw
        contact = np.nan_to_num(tactile.contact_points, nan=0.0)
        p_hand = hand.joint_positions_m if hand.joint_positions_m is not None else np.zeros((16, 3))
        return Observation(
            stamp_s=now,
            a_hand=hand.positions_rad.astype(np.float32),
            p_hand=np.asarray(p_hand, dtype=np.float32),
            wrist_pos=arm.wrist_pose.position.astype(np.float32),
            wrist_rot6d=mat_to_rot6d(arm.wrist_pose.rotation).astype(np.float32),
            wrist_quat=arm.wrist_pose.quat.copy(),
            obj_pose=np.array([pose.x, pose.y, yaw], dtype=np.float32),
            obj_tilt_rad=obj.tilt_rad,
            contact_pos=contact.astype(np.float32),
            in_contact=tactile.in_contact.astype(bool),
            force=tactile.depth_m.astype(np.float32),
            tactile=tactile.field.astype(np.float32),
            object_lost=obj.lost,
            a_hand_cmd=hand.targets_rad.astype(np.float32),
            wrist_pos_cmd=arm.target_pose.position.astype(np.float32),
            wrist_rot6d_cmd=mat_to_rot6d(arm.target_pose.rotation).astype(np.float32),
        )


class History:
    """The last ``length`` observations (T_p), padded at the start by repeating the first."""

    def __init__(self, length: int = 5):
        if length < 1:
            raise ValueError(f"history length must be >= 1, got {length}")
        self.length = length
        self._frames: deque[Observation] = deque(maxlen=length)

    def push(self, obs: Observation) -> None:
        self._frames.append(obs)

    def clear(self) -> None:
        self._frames.clear()

    def __len__(self) -> int:
        return len(self._frames)

    @property
    def latest(self) -> Observation:
        if not self._frames:
            raise IndexError("history is empty")
        return self._frames[-1]

    def arrays(self) -> dict[str, np.ndarray]:
        """Each step field stacked over the history, oldest first: (T_p, ...); the commands under their
        dataset names (:data:`COMMAND_FIELDS`)."""
        if not self._frames:
            raise IndexError("history is empty")
        frames = list(self._frames)
        per = [f.arrays() for f in [frames[0]] * (self.length - len(frames)) + frames]
        return {k: np.stack([p[k] for p in per]) for k in per[0]}


class PoseAverage:
    """The mean object pose (x, y, unwrapped yaw) of the last ``length`` observations in which the
    tracker saw the object; frames with a lost (held) pose are skipped, not counted twice."""

    def __init__(self, length: int):
        if length < 1:
            raise ValueError(f"pose average length must be >= 1, got {length}")
        self._poses: deque[np.ndarray] = deque(maxlen=length)
        self._lost_streak = 0

    def push(self, obs: Observation) -> None:
        if obs.object_lost:
            self._lost_streak += 1
            return
        self._lost_streak = 0
        self._poses.append(np.asarray(obs.obj_pose, dtype=float))

    def mean(self, require_latest: bool = True) -> Pose2D | None:
        """The mean pose; None before any seen frame or, with ``require_latest``, while the latest
        frame's pose is lost."""
        if not self._poses or (require_latest and self._lost_streak):
            return None
        m = np.mean(np.stack(self._poses), axis=0)
        return Pose2D(float(m[0]), float(m[1]), float(m[2]))

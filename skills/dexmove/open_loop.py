"""The open-loop baseline (paper Sec. 5.1): replay a previously successful trajectory without feedback.

For a trial, the library episode (:mod:`dexmove.data.library`) whose target - expressed in its
object's start frame - is nearest to the trial's is chosen (same object preferred), moved into the
trial object's start frame, and played back at 30 Hz: its contact pose through the skill's normal
approach, then its planned hand states frame by frame. The object's tracked pose is read only to place
the trajectory at the start and to notice success; it never steers the motion.
"""

from __future__ import annotations

import numpy as np

from dexmove.data.library import TrajectoryLibrary, from_frame, relative_target

from .planners import HandPlan


class OpenLoopReplay:
    """Contact planner, force planner and motion policy in one: a trajectory picked at contact time."""

    def __init__(self, library: TrajectoryLibrary, object_name: str | None = None, t_f: int = 5):
        self.library = library
        self.object_name = object_name
        self.t_f = t_f
        self._plan: np.ndarray | None = None
        self._length = 0
        self._cursor = 0

    # ContactPlanner
    def propose(self, cloud_m, obj_pose, target, k, seed):
        o = np.asarray(obj_pose, dtype=float)
        i = self.library.nearest(relative_target(o, np.asarray(target, float)), self.object_name)
        self._plan = from_frame(self.library.plan[i], o[:2], float(o[2]))
        self._length = int(self.library.length[i])
        self._cursor = 0
        contact = from_frame(self.library.contact[i], o[:2], float(o[2]))
        return np.repeat(contact[None], k, axis=0)

    # ForcePlanner
    def reset(self) -> None:
        self._cursor = 0

    def plan(self, history, target):
        return np.zeros((self.t_f, 4), dtype=np.float32)

    # MotionPolicy
    def predict(self, history, target, forces, seed):
        if self._plan is None:
            raise RuntimeError("open-loop replay: propose() picks the trajectory before predict()")
        idx = np.minimum(np.arange(self._cursor, self._cursor + self.t_f), self._length - 1)
        self._cursor += self.t_f
        frames = self._plan[idx]
        return HandPlan(frames[:, :16], frames[:, 22:25], frames[:, 16:22], finished=self._cursor >= self._length)

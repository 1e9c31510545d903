"""What the "move object to pose" skill asks of its learned (or heuristic) components.

Three roles, each a small protocol so that the DexMove networks, the ablations and any user-supplied
planner plug into the same closed loop (paper Fig. 4 / Fig. 10):

* :class:`ContactPlanner` - the contact-establishment policy (Sec. 4.1): K candidate contact hand poses
  ``(A_hand (16,), R_wrist rot6d (6,), T_wrist (3,))`` from the object point cloud and the target, as
  rows of a (K, 25) array (the network's output); :class:`ContactCandidate` names the parts of a row.
* :class:`ForcePlanner` - TaFo-Net (Sec. 4.3) or the heuristic force rule: the planned per-finger force
  ``G_{1:T_f}`` (T_f, 4), indentation depth in metres, from the history and the target.
* :class:`MotionPolicy` - DexMove-Policy (Sec. 4.2): T_f future hand states from the history, the
  target and the planned forces.

Histories are dicts of the dataset's step-array names stacked over T_p frames (oldest first), exactly
as :meth:`skills.observation.History.arrays` returns them; every quantity is in the table frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from dexmove.data.schema import HAND_A, HAND_DIM, HAND_POS, HAND_ROT6D
from hardware.geometry import Pose3D, mat_to_quat, rot6d_to_mat


@dataclass(frozen=True)
class ContactCandidate:
    """One contact hand pose, table frame: ``a_hand`` (16,) rad, ``wrist_rot6d`` (6,), ``wrist_pos`` (3,) m."""

    a_hand: np.ndarray
    wrist_rot6d: np.ndarray
    wrist_pos: np.ndarray

    @classmethod
    def from_vector(cls, v: np.ndarray) -> ContactCandidate:
        """From a hand vector (25,) = (A_hand, R_wrist 6-D, T_wrist) (:data:`dexmove.data.schema.HAND_DIM`)."""
        v = np.asarray(v, dtype=float)
        if v.shape != (HAND_DIM,):
            raise ValueError(f"a contact candidate is a ({HAND_DIM},) hand vector, got shape {v.shape}")
        return cls(v[HAND_A], v[HAND_ROT6D], v[HAND_POS])

    @property
    def vector(self) -> np.ndarray:
        """(25,) the hand vector again."""
        return np.concatenate([self.a_hand, self.wrist_rot6d, self.wrist_pos])

    @property
    def wrist_rotation(self) -> np.ndarray:
        """R_wrist (3, 3)."""
        return rot6d_to_mat(self.wrist_rot6d)

    @property
    def wrist_pose(self) -> Pose3D:
        return Pose3D(self.wrist_pos.copy(), mat_to_quat(self.wrist_rotation))

    @property
    def qpos(self) -> np.ndarray:
        """(23,) wrist position, quaternion (w, x, y, z) and A_hand: the kinematic hand's configuration."""
        return np.concatenate([self.wrist_pos, mat_to_quat(self.wrist_rotation), self.a_hand])


@dataclass(frozen=True)
class HandPlan:
    """T_f future hand states, table frame: ``a_hand`` (T_f, 16) rad, ``wrist_pos`` (T_f, 3) m,
    ``wrist_rot6d`` (T_f, 6)."""

    a_hand: np.ndarray
    wrist_pos: np.ndarray
    wrist_rot6d: np.ndarray
    finished: bool = False
    """The planner has nothing after this chunk (a replayed trajectory ends): the push phase ends."""
    expert: HandPlan | None = None
    """What an expert planner would do from this state (``skills.dexmove.dagger``): stored as the training label
    by a recorder; the skill executes this plan, not the expert's."""

    def __post_init__(self) -> None:
        t = self.a_hand.shape[0]
        if self.a_hand.shape != (t, 16) or self.wrist_pos.shape != (t, 3) or self.wrist_rot6d.shape != (t, 6):
            raise ValueError(f"HandPlan shapes {self.a_hand.shape}, {self.wrist_pos.shape}, {self.wrist_rot6d.shape}; "
                             f"expected (T_f, 16), (T_f, 3), (T_f, 6)")
        for name in ("a_hand", "wrist_pos", "wrist_rot6d"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise ValueError(f"HandPlan.{name} contains NaN or inf")

    @property
    def horizon(self) -> int:
        return int(self.a_hand.shape[0])


class ContactPlanner(Protocol):
    def propose(self, cloud_m: np.ndarray, obj_pose: np.ndarray, target: np.ndarray, k: int,
                seed: int) -> np.ndarray:
        """K candidates (k, 25) = (A_hand 16, R_wrist rot6d 6, T_wrist 3), table frame (rows of
        :class:`ContactCandidate`).

        ``cloud_m`` (N, 3) object points, ``obj_pose`` / ``target`` (3,) = (x, y, yaw)."""
        ...


class ForcePlanner(Protocol):
    def reset(self) -> None:
        """Forget any state from a previous run."""
        ...

    def plan(self, history: dict[str, np.ndarray], target: np.ndarray) -> np.ndarray:
        """Planned forces G_{1:T_f} (T_f, 4): indentation depth per finger, m."""
        ...


class MotionPolicy(Protocol):
    def predict(self, history: dict[str, np.ndarray], target: np.ndarray, forces: np.ndarray,
                seed: int) -> HandPlan:
        """T_f future hand states given the T_p history, the target (3,) and planned forces (T_f, 4)."""
        ...

    # Optional: ``set_object(cloud_m (N, 3), obj_pose (3,))`` - a planner that uses the object's shape
    # defines it; the skill calls it with the perceived point cloud before every contact attempt.

"""The DexMove dataset schema: every array an episode stores, with shape, dtype, unit and frame.

One schema serves the three producers - trajectory synthesis (paper Sec. 3.1), simulated
demonstrations and recorded human demonstrations (Sec. 3.2) - and the three consumers (the contact
policy, DexMove-Policy and TaFo-Net). A producer fills the arrays it has; ``kind`` records which
producer wrote an episode and :data:`REQUIRED` says which arrays each kind must provide.

Conventions
-----------
* Time runs at 30 Hz (``FRAME_HZ``); frame 0 of a step-array is the moment contact is established
  (synthesis) or recording starts (demonstrations).
* Positions are metres and angles radians in the *table frame* (origin at the table-top centre, +z up,
  +x away from the robot) unless the frame column says otherwise.
* Object pose is 3-DoF: ``(x, y, yaw)``; yaw is unwrapped along an episode (no jumps of 2 pi).
* Rotations are continuous 6-D (the first two columns of the rotation matrix, Zhou et al. 2019;
  ``hardware.geometry.rot6d``).
* The tactile field V is normalised per channel as ``hardware.tactile_layout.TactileScales`` says:
  (shear dir x, shear dir y, shear magnitude, normal), each in [-1, 1].
* ``_plan`` arrays are what the synthesis planned (eq. 3-8); the unsuffixed arrays are what the
  physics replay measured. Demonstrations have only measured arrays.

Shapes use ``T`` for the episode's frame count, ``J = 16`` hand joints, ``F = 4`` fingers, ``v = 33``
markers, ``C = 4`` channels and ``N`` points of the object point cloud.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from hardware.control import CONTROL_HZ
from hardware.tactile_layout import NUM_CHANNELS, NUM_MARKERS

FRAME_HZ = CONTROL_HZ
"""Frame rate of every step-array (Hz)."""
NUM_FINGERS = 4
"""F: fingers with a tactile sensor, in the order index, middle, ring, thumb."""
NUM_JOINTS = 16
"""J: hand joints (Allegro order, ``hardware.allegro.JOINT_NAMES``)."""
POINT_CLOUD_SIZE = 1024
"""N: points of the stored object point cloud at contact time."""
SCHEMA_VERSION = 1

LABEL_HORIZON = 5
"""H: frames of an expert label (``*_label`` arrays), the policy's T_f."""

EpisodeKind = Literal["synthesis", "sim_demo", "human_demo", "rollout", "relabel"]
EPISODE_KINDS: tuple[str, ...] = ("synthesis", "sim_demo", "human_demo", "rollout", "relabel")
"""``rollout``: one push segment of a planner running the skill in closed loop in simulation
(``dexmove record rollouts``); its ``_plan`` arrays are the commands being tracked at each frame.
``relabel``: a push segment driven (partly) by a learned policy, with the expert's plan for the states
it visited stored as ``*_label`` arrays at the frames where the expert was asked (DAgger,
``dexmove record rollouts --method dagger``)."""


@dataclass(frozen=True)
class ArraySpec:
    """One stored array.

    ``shape`` excludes the leading axis: time for step-arrays (``per="step"``), episodes for
    episode-arrays (``per="episode"``)."""

    name: str
    per: Literal["step", "episode"]
    shape: tuple[int, ...]
    dtype: str
    unit: str
    frame: str
    paper: str
    doc: str

    def check(self, value: np.ndarray, where: str) -> np.ndarray:
        """``value`` coerced to this spec's dtype; ValueError naming ``where`` on a bad shape or NaN."""
        arr = np.asarray(value)
        want = self.shape if self.per == "episode" else (None, *self.shape)
        got = arr.shape
        if len(got) != len(want) or any(w is not None and w != g for w, g in zip(want, got, strict=True)):
            lead = "(T, " if self.per == "step" else "("
            raise ValueError(f"{where}: array {self.name!r} has shape {got}, expected {lead}"
                             f"{', '.join(map(str, self.shape))}{')' if self.shape or self.per == 'episode' else ')'}")
        if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
            raise ValueError(f"{where}: array {self.name!r} contains NaN or inf")
        return arr.astype(self.dtype, copy=False)


_J, _F, _V, _C = NUM_JOINTS, NUM_FINGERS, NUM_MARKERS, NUM_CHANNELS

_CORE_STEP_ARRAYS: tuple[ArraySpec, ...] = (
    ArraySpec("a_hand", "step", (_J,), "float32", "rad", "joint", "A_hand",
              "measured hand joint angles"),
    ArraySpec("p_hand", "step", (_J, 3), "float32", "m", "table", "P_hand",
              "measured joint anchor positions"),
    ArraySpec("wrist_pos", "step", (3,), "float32", "m", "table", "T_wrist",
              "measured wrist position"),
    ArraySpec("wrist_rot6d", "step", (6,), "float32", "1", "table", "R_wrist",
              "measured wrist rotation, continuous 6-D"),
    ArraySpec("obj_pose", "step", (3,), "float32", "m, m, rad", "table", "P_obj, omega_obj",
              "measured object (x, y, yaw), yaw unwrapped"),
    ArraySpec("contact_pos", "step", (_F, 3), "float32", "m", "fingertip", "C",
              "contact point per finger in its fingertip frame; zeros where not in contact"),
    ArraySpec("in_contact", "step", (_F,), "bool", "1", "-", "-",
              "finger touches the object"),
    ArraySpec("force", "step", (_F,), "float32", "m", "-", "G",
              "per-finger pressing force as sensor indentation depth D_sensor (eq. 4)"),
    ArraySpec("tactile", "step", (_F, _V, _C), "float16", "1 (normalised)", "marker tangent basis", "V",
              "tactile vector field per finger"),
    ArraySpec("a_hand_plan", "step", (_J,), "float32", "rad", "joint", "A_hand (eq. 7)",
              "planned joint angles, the open-loop command"),
    ArraySpec("wrist_pos_plan", "step", (3,), "float32", "m", "table", "T_wrist (eq. 7)",
              "planned wrist position"),
    ArraySpec("wrist_rot6d_plan", "step", (6,), "float32", "1", "table", "R_wrist (eq. 7)",
              "planned wrist rotation"),
    ArraySpec("obj_pose_plan", "step", (3,), "float32", "m, m, rad", "table", "P_obj_t, omega_obj_t",
              "interpolated object path"),
    ArraySpec("tip_pos_plan", "step", (_F, 3), "float32", "m", "table", "P_TIP_t hat (eq. 3, 5)",
              "planned fingertip positions after force augmentation"),
    ArraySpec("force_plan", "step", (_F,), "float32", "m", "-", "G (eq. 4-5)",
              "planned indentation surrogate"),
)

_H = LABEL_HORIZON
LABEL_ARRAYS: tuple[ArraySpec, ...] = (
    ArraySpec("has_label", "step", (), "bool", "1", "-", "-",
              "the expert was asked at this frame: the *_label arrays hold its plan"),
    ArraySpec("a_hand_label", "step", (_H, _J), "float32", "rad", "joint", "A_hand (eq. 10 X_1)",
              "expert's planned joint commands for the next H frames"),
    ArraySpec("wrist_pos_label", "step", (_H, 3), "float32", "m", "table", "T_wrist",
              "expert's planned wrist positions for the next H frames"),
    ArraySpec("wrist_rot6d_label", "step", (_H, 6), "float32", "1", "table", "R_wrist",
              "expert's planned wrist rotations for the next H frames"),
    ArraySpec("p_hand_label", "step", (_H, _J, 3), "float32", "m", "table", "P_hand",
              "joint anchors of the expert's plan (forward kinematics)"),
    ArraySpec("force_label", "step", (_H, _F), "float32", "m", "-", "G_{1:T_f}",
              "the force plan the expert was given (the policy's G input for this label)"),
)
"""Expert labels of ``relabel`` episodes. Stores created before they existed lack them; reading one
gives zeros (no label)."""
STEP_ARRAYS: tuple[ArraySpec, ...] = _CORE_STEP_ARRAYS + LABEL_ARRAYS
LABEL_NAMES = frozenset(a.name for a in LABEL_ARRAYS)

HAND_A = slice(0, _J)
"""A_hand (16,) rad in a hand vector (``contact_hand``, a library plan frame, the contact policy's X_1)."""
HAND_ROT6D = slice(_J, _J + 6)
"""R_wrist as the 6-D rotation (first two columns) in a hand vector."""
HAND_POS = slice(_J + 6, _J + 9)
"""T_wrist (3,) m in a hand vector."""
HAND_DIM = _J + 9
"""Length of a hand vector: (A_hand, R_wrist 6-D, T_wrist) = 25."""

EPISODE_ARRAYS: tuple[ArraySpec, ...] = (
    ArraySpec("target", "episode", (3,), "float32", "m, m, rad", "table", "P_target, omega_target",
              "goal object pose (x, y, yaw); yaw relative turns are target[2] - obj_init[2]"),
    ArraySpec("obj_init", "episode", (3,), "float32", "m, m, rad", "table", "P_obj_0",
              "object pose at frame 0"),
    ArraySpec("contact_hand", "episode", (HAND_DIM,), "float32", "rad | 1 | m", "table",
              "(A_hand, R_wrist, T_wrist)_0",
              "contact hand pose: 16 joint angles, wrist rot6d, wrist position; the contact policy's X_1"),
    ArraySpec("point_cloud", "episode", (POINT_CLOUD_SIZE, 3), "float32", "m", "table", "D",
              "object surface point cloud at contact time"),
    ArraySpec("point_cloud_camera", "episode", (POINT_CLOUD_SIZE, 3), "float32", "m", "table", "D (cameras)",
              "the object cloud the three depth cameras give at the episode's start (sensor errors, hand out of "
              "view; synthesis with camera_clouds); zeros where not recorded (meta camera_cloud false)"),
    ArraySpec("final_error", "episode", (2,), "float32", "m, rad", "-", "-",
              "replay's final position error and absolute yaw error"),
    ArraySpec("success", "episode", (), "bool", "1", "-", "-",
              "the replay reached the target within the success threshold"),
    ArraySpec("unit_id", "episode", (), "int64", "1", "-", "-",
              "work unit that produced the episode (seeds derive from it; resume skips done units)"),
)

ALL_ARRAYS: dict[str, ArraySpec] = {a.name: a for a in STEP_ARRAYS + EPISODE_ARRAYS}

_MEASURED = ("a_hand", "p_hand", "wrist_pos", "wrist_rot6d", "obj_pose", "contact_pos", "in_contact",
             "force", "tactile")
_PLANNED = ("a_hand_plan", "wrist_pos_plan", "wrist_rot6d_plan", "obj_pose_plan", "tip_pos_plan",
            "force_plan")
REQUIRED: dict[str, tuple[str, ...]] = {
    "synthesis": _MEASURED + _PLANNED + ("target", "obj_init", "contact_hand", "point_cloud",
                                          "final_error", "success", "unit_id"),
    "sim_demo": _MEASURED + ("target", "obj_init", "final_error", "success", "unit_id"),
    "human_demo": ("obj_pose", "tactile", "in_contact", "force", "target", "obj_init", "unit_id"),
    "rollout": _MEASURED + ("a_hand_plan", "wrist_pos_plan", "wrist_rot6d_plan", "target", "obj_init",
                            "contact_hand", "point_cloud", "final_error", "success", "unit_id"),
}
REQUIRED["relabel"] = REQUIRED["rollout"] + tuple(a.name for a in LABEL_ARRAYS)
"""Arrays each episode kind must provide; the others are stored as zeros and flagged absent."""


def schema_table_markdown() -> str:
    """The schema as a Markdown table (used by ``dexmove data info`` and the docs)."""
    rows = ["| name | per | shape | dtype | unit | frame | paper | meaning |", "|---|---|---|---|---|---|---|---|"]
    for a in STEP_ARRAYS + EPISODE_ARRAYS:
        lead = "T" if a.per == "step" else ""
        shape = ", ".join([lead, *map(str, a.shape)] if lead else list(map(str, a.shape))) or "scalar"
        rows.append(f"| `{a.name}` | {a.per} | ({shape}) | {a.dtype} | {a.unit} | {a.frame} | {a.paper} | {a.doc} |")
    return "\n".join(rows)

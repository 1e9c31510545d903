"""From table-frame arrays (a batch of windows or episodes) to the canonical quantities each network
sees, and back. Shared by training and the inference API, so both see exactly the same inputs.

Window batches are dicts of tensors keyed as :mod:`dexmove.data.windows` writes them:
``hist.<array>`` (B, T_p, ...) the history frames ending at the current frame, ``fut.<array>``
(B, T_f, ...) the frames after it, ``hist_mask`` (B, T_p) True for real (not padded) frames, and
``ep.<array>`` the episode arrays (B, ...). Everything canonical is in the frame of the object at the
current frame (:mod:`.frames`).
"""

from __future__ import annotations

import torch

from .frames import (
    compose_rot6d,
    points_from_canon,
    points_to_canon,
    pose2d_to_canon,
    relative_rot6d,
    rot6d_rotate_z,
)

J, F, V, C = 16, 4, 33, 4

POLICY_HIST_DIM = (J * 3 + J + 6 + 3 + 3 + F * 3 + F + F) + (J * 3 + J + 3 + 3)
"""Per history frame: P_hand (48), A_hand (16), R_wrist (6), T_wrist (3), object (x, y, yaw) (3),
contact points C (12, fingertip frames), force G (4), in-contact flags (4), all canonical (96); then the
same frame relative to the current one, which makes velocities explicit: P_hand, A_hand, T_wrist and
object pose minus their current values (70) = 166."""
POLICY_CMD_DIM = J + 3 + 6
"""With ``PolicyConfig.command_input``, per history frame: the command minus the measurement, A_hand (16),
T_wrist (3, canonical), and R_wrist^T R_wrist_cmd (6) = 25 (appended after the 166)."""
POLICY_OUT_DIM = J * 3 + J + 6 + 3
"""Per future frame of X_1 (eq. 10), relative to the current hand state: P_hand - P_hand_0 (48, canonical),
A_hand - A_hand_0 (16), R_wrist_0^T R_wrist (6), T_wrist - T_wrist_0 (3, canonical) = 73."""
CONTACT_OUT_DIM = J + 6 + 3
"""Contact X_1: A_hand (16), R_wrist (6, canonical), T_wrist (3, canonical) = 25."""

POLICY_HAND_ARRAYS = ("p_hand", "a_hand", "wrist_rot6d", "wrist_pos")
POLICY_ARRAYS = POLICY_HAND_ARRAYS + ("obj_pose", "contact_pos", "force", "in_contact")
POLICY_PLAN_ARRAYS = ("a_hand_plan", "wrist_rot6d_plan", "wrist_pos_plan")
"""With ``PolicyConfig.future_source == "plan"`` the future A_hand, R_wrist, T_wrist come from these."""
TAFO_ARRAYS = ("tactile", "obj_pose")


def current_frame(obj_pose_now: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Origin (B, 2) and yaw (B,) of the canonical frame from the current object pose (B, 3)."""
    return obj_pose_now[:, :2], obj_pose_now[:, 2]


# ---------------------------------------------------------------------- DexMove-Policy
def policy_history(h: dict[str, torch.Tensor], origin: torch.Tensor, yaw: torch.Tensor,
                   cmd: dict[str, torch.Tensor] | None = None) -> torch.Tensor:
    """History arrays ``h[name]`` (B, T_p, ...) in the table frame -> (B, T_p, POLICY_HIST_DIM) canonical;
    with ``cmd`` (the ``*_plan`` commands of the same frames, keyed by :data:`POLICY_PLAN_ARRAYS`) another
    :data:`POLICY_CMD_DIM` values of command offset per frame."""
    b, tp = h["a_hand"].shape[:2]
    p_c = points_to_canon(h["p_hand"], origin, yaw).reshape(b, tp, J * 3)
    w_c = points_to_canon(h["wrist_pos"], origin, yaw)
    o_c = pose2d_to_canon(h["obj_pose"], origin, yaw)
    parts = [
        p_c,
        h["a_hand"],
        rot6d_rotate_z(h["wrist_rot6d"], -yaw),
        w_c,
        o_c,
        h["contact_pos"].reshape(b, tp, F * 3),
        h["force"],
        h["in_contact"].to(h["force"].dtype),
        p_c - p_c[:, -1:],
        h["a_hand"] - h["a_hand"][:, -1:],
        w_c - w_c[:, -1:],
        o_c - o_c[:, -1:],
    ]
    if cmd is not None:
        parts += [cmd["a_hand_plan"] - h["a_hand"],
                  points_to_canon(cmd["wrist_pos_plan"], origin, yaw) - w_c,
                  relative_rot6d(h["wrist_rot6d"], cmd["wrist_rot6d_plan"])]
    return torch.cat(parts, dim=-1)


def policy_hist_dim(command_input: bool) -> int:
    return POLICY_HIST_DIM + (POLICY_CMD_DIM if command_input else 0)


def policy_encode_future(fut: dict[str, torch.Tensor], cur: dict[str, torch.Tensor], origin: torch.Tensor,
                         yaw: torch.Tensor) -> torch.Tensor:
    """Future hand states (B, T_f, ...) table frame -> X_1 (B, T_f, POLICY_OUT_DIM) relative to ``cur`` (B, ...)."""
    b, tf = fut["a_hand"].shape[:2]
    p_c = points_to_canon(fut["p_hand"], origin, yaw) - points_to_canon(cur["p_hand"], origin, yaw)[:, None]
    w_c = points_to_canon(fut["wrist_pos"], origin, yaw) - points_to_canon(cur["wrist_pos"], origin, yaw)[:, None]
    rel = relative_rot6d(cur["wrist_rot6d"][:, None], fut["wrist_rot6d"])
    return torch.cat([p_c.reshape(b, tf, J * 3), fut["a_hand"] - cur["a_hand"][:, None], rel, w_c], dim=-1)


def policy_decode_future(x1: torch.Tensor, cur: dict[str, torch.Tensor], origin: torch.Tensor,
                         yaw: torch.Tensor) -> dict[str, torch.Tensor]:
    """Inverse of :func:`policy_encode_future`: X_1 (B, T_f, 73) -> table-frame ``p_hand`` (B, T_f, 16, 3),
    ``a_hand`` (B, T_f, 16), ``wrist_rot6d`` (B, T_f, 6, orthonormal), ``wrist_pos`` (B, T_f, 3)."""
    b, tf = x1.shape[:2]
    dp = x1[..., : J * 3].reshape(b, tf, J, 3)
    da = x1[..., J * 3: J * 4]
    rel = x1[..., J * 4: J * 4 + 6]
    dw = x1[..., J * 4 + 6:]
    p_c = points_to_canon(cur["p_hand"], origin, yaw)[:, None] + dp
    w_c = points_to_canon(cur["wrist_pos"], origin, yaw)[:, None] + dw
    return {
        "p_hand": points_from_canon(p_c, origin, yaw),
        "a_hand": cur["a_hand"][:, None] + da,
        "wrist_rot6d": compose_rot6d(cur["wrist_rot6d"][:, None], rel),
        "wrist_pos": points_from_canon(w_c, origin, yaw),
    }


def policy_fields(batch: dict[str, torch.Tensor], command_input: bool = False) -> dict[str, torch.Tensor]:
    """A window batch -> the policy's raw (unnormalised) canonical fields: ``hist`` (B, T_p, 166),
    ``hist_mask`` (B, T_p) float, ``target`` (B, 3), ``force_plan`` (B, T_f, F) = the measured future force
    (m, the G_{1:T_f} input in training) and ``x1`` (B, T_f, 73). When the batch carries
    ``fut.<name>_plan`` arrays (:data:`POLICY_PLAN_ARRAYS`), X_1's A_hand, R_wrist and T_wrist are the planned
    commands relative to the *current command* (``hist.<name>_plan`` at the current frame): increments of
    the plan, free of the steady tracking offset between command and measurement, which would otherwise be
    re-applied, and integrate, every chunk. Decoding (:func:`policy_decode_future`) adds them to the state
    it is given; a controller adds the increments to its own last command (``skills.dexmove``).
    ``command_input``: ``hist`` also carries the command offsets (``hist.<name>_plan``, see
    :func:`policy_history`)."""
    h = {n: batch[f"hist.{n}"] for n in POLICY_ARRAYS}
    cmd = {n: batch[f"hist.{n}"] for n in POLICY_PLAN_ARRAYS} if command_input else None
    origin, yaw = current_frame(h["obj_pose"][:, -1])
    cur = {n: h[n][:, -1] for n in POLICY_HAND_ARRAYS}
    fut = {n: batch[f"fut.{n}"] for n in POLICY_HAND_ARRAYS}
    for n in ("a_hand", "wrist_rot6d", "wrist_pos"):  # the planned commands, when the batch has them:
        if f"fut.{n}_plan" in batch:                   # X_1 = their increments from the current command
            fut[n] = batch[f"fut.{n}_plan"]
            if f"hist.{n}_plan" in batch:
                cur[n] = batch[f"hist.{n}_plan"][:, -1]
    return {
        "hist": policy_history(h, origin, yaw, cmd),
        "hist_mask": batch["hist_mask"].to(h["force"].dtype),
        "target": pose2d_to_canon(batch["ep.target"], origin, yaw),
        "force_plan": batch["fut.force"],
        "x1": policy_encode_future(fut, cur, origin, yaw),
    }


# ---------------------------------------------------------------------- TaFo-Net
def tafo_fields(batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """A window batch -> TaFo-Net's raw fields: ``tactile`` (B, T_p, F, 33, 4), ``obj`` (B, T_p, 3) and
    ``target`` (B, 3) canonical, ``hist_mask`` (B, T_p) bool, ``v_future`` (B, T_f, F, 33, 4)."""
    obj = batch["hist.obj_pose"]
    origin, yaw = current_frame(obj[:, -1])
    out = {
        "tactile": batch["hist.tactile"].float(),
        "obj": pose2d_to_canon(obj, origin, yaw),
        "target": pose2d_to_canon(batch["ep.target"], origin, yaw),
        "hist_mask": batch["hist_mask"].bool(),
    }
    if "fut.tactile" in batch:
        out["v_future"] = batch["fut.tactile"].float()
    return out


# ---------------------------------------------------------------------- contact policy
def contact_fields(batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """Episode arrays -> ``points`` (B, N, 3) canonical (frame of ``obj_init``), ``target`` (B, 3) relative to
    ``obj_init``, and (if ``ep.contact_hand`` is there) ``x1`` (B, 25) canonical contact hand pose."""
    origin, yaw = current_frame(batch["ep.obj_init"])
    out = {
        "points": points_to_canon(batch["ep.point_cloud"], origin, yaw),
        "target": pose2d_to_canon(batch["ep.target"], origin, yaw),
    }
    if "ep.contact_hand" in batch:
        out["x1"] = contact_encode(batch["ep.contact_hand"], origin, yaw)
    return out


def contact_encode(hand: torch.Tensor, origin: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
    """Table-frame (A_hand, R_wrist 6-D, T_wrist) (B, 25) -> canonical."""
    return torch.cat([hand[:, :J], rot6d_rotate_z(hand[:, J:J + 6], -yaw),
                      points_to_canon(hand[:, J + 6:], origin, yaw)], dim=-1)


def contact_decode(x1: torch.Tensor, origin: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
    """Inverse of :func:`contact_encode` (the rotation is orthonormalised): (B, 25) -> (B, 25) table frame."""
    r6 = compose_rot6d(torch.zeros_like(x1[:, J:J + 6]) + _IDENTITY6.to(x1), x1[:, J:J + 6])
    return torch.cat([x1[:, :J], rot6d_rotate_z(r6, yaw), points_from_canon(x1[:, J + 6:], origin, yaw)], dim=-1)


_IDENTITY6 = torch.tensor([1.0, 0.0, 0.0, 0.0, 1.0, 0.0])

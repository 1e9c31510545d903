"""The canonical object frame: inverse maps, invariance under moving the whole scene, rotations."""

from __future__ import annotations

import numpy as np
import torch

from dexmove.nets import features
from dexmove.nets.frames import (
    compose_rot6d,
    matrix_to_rot6d,
    points_from_canon,
    points_to_canon,
    pose2d_from_canon,
    pose2d_to_canon,
    relative_rot6d,
    rot6d_rotate_z,
    rot6d_to_matrix,
)
from hardware.geometry import rot6d_to_mat, rot_z


def _rand_rot6d(n, g):
    q = torch.nn.functional.normalize(torch.randn(n, 4, generator=g), dim=-1)
    w, x, y, z = q.unbind(-1)
    R = torch.stack([
        torch.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        torch.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        torch.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)], -2)
    return matrix_to_rot6d(R)


def test_maps_invert_each_other():
    g = torch.Generator().manual_seed(0)
    origin, yaw = torch.randn(4, 2, generator=g), torch.randn(4, generator=g) * 3
    p = torch.randn(4, 7, 16, 3, generator=g)
    assert torch.allclose(points_from_canon(points_to_canon(p, origin, yaw), origin, yaw), p, atol=1e-5)
    pose = torch.randn(4, 5, 3, generator=g)
    assert torch.allclose(pose2d_from_canon(pose2d_to_canon(pose, origin, yaw), origin, yaw), pose, atol=1e-5)
    r = _rand_rot6d(4, g)
    r2 = _rand_rot6d(4, g)
    assert torch.allclose(compose_rot6d(r, relative_rot6d(r, r2)), r2, atol=1e-5)
    assert torch.allclose(rot6d_rotate_z(rot6d_rotate_z(r, yaw), -yaw), r, atol=1e-5)


def test_canonical_frame_puts_the_object_at_the_origin_facing_x():
    origin, yaw = torch.tensor([[0.3, -0.1]]), torch.tensor([0.8])
    pose = torch.tensor([[0.3, -0.1, 0.8]])
    assert torch.allclose(pose2d_to_canon(pose, origin, yaw), torch.zeros(1, 3), atol=1e-6)
    ahead = torch.tensor([[0.3 + np.cos(0.8) * 0.1, -0.1 + np.sin(0.8) * 0.1, 0.05]], dtype=torch.float32)
    assert torch.allclose(points_to_canon(ahead, origin, yaw), torch.tensor([[0.1, 0.0, 0.05]]), atol=1e-6)
    # yaw differences are not wrapped: a target 190 degrees away stays 190
    tgt = torch.tensor([[0.3, -0.1, 0.8 + np.deg2rad(190)]], dtype=torch.float32)
    assert torch.allclose(pose2d_to_canon(tgt, origin, yaw)[0, 2], torch.tensor(np.deg2rad(190), dtype=torch.float32))


def test_rot6d_matches_hardware_geometry_and_rotate_z():
    g = torch.Generator().manual_seed(1)
    r = _rand_rot6d(3, g) + 0.05 * torch.randn(3, 6, generator=g)  # not quite orthonormal
    for i in range(3):
        assert np.allclose(rot6d_to_matrix(r[i]).numpy(), rot6d_to_mat(r[i].numpy()), atol=1e-5)
    R = rot6d_to_matrix(rot6d_rotate_z(r, torch.full((3,), 0.4))).numpy()
    assert np.allclose(R, rot_z(0.4) @ rot6d_to_matrix(r).numpy(), atol=1e-5)


def test_policy_features_do_not_change_when_the_scene_moves(fitted):
    _, batch = fitted("policy")
    f1 = features.policy_fields(batch)
    yaw, t = 2.1, torch.tensor([0.4, -0.2])
    moved = dict(batch)
    R = torch.as_tensor(rot_z(yaw), dtype=torch.float32)
    for pre in ("hist.", "fut."):
        for n in ("p_hand", "wrist_pos"):
            moved[pre + n] = batch[pre + n] @ R.T + torch.cat([t, torch.zeros(1)])
        moved[pre + "wrist_rot6d"] = rot6d_rotate_z(batch[pre + "wrist_rot6d"], torch.full((8,), yaw))
        op = batch[pre + "obj_pose"]
        moved[pre + "obj_pose"] = torch.cat([op[..., :2] @ R[:2, :2].T + t, op[..., 2:] + yaw], -1)
    for pre in ("hist.", "fut."):  # the planned commands move with the scene too
        moved[pre + "wrist_pos_plan"] = batch[pre + "wrist_pos_plan"] @ R.T + torch.cat([t, torch.zeros(1)])
        moved[pre + "wrist_rot6d_plan"] = rot6d_rotate_z(batch[pre + "wrist_rot6d_plan"], torch.full((8,), yaw))
    tg = batch["ep.target"]
    moved["ep.target"] = torch.cat([tg[:, :2] @ R[:2, :2].T + t, tg[:, 2:] + yaw], -1)
    f2 = features.policy_fields(moved)
    for k in f1:
        assert torch.allclose(f1[k], f2[k], atol=2e-5), k
    # and X_1 decodes back to the future hand states
    h = {n: batch[f"hist.{n}"] for n in features.POLICY_ARRAYS}
    origin, yaw0 = features.current_frame(h["obj_pose"][:, -1])
    cur = {n: h[n][:, -1] for n in features.POLICY_HAND_ARRAYS}
    dec = features.policy_decode_future(f1["x1"], cur, origin, yaw0)
    assert torch.allclose(dec["p_hand"], batch["fut.p_hand"], atol=1e-5)
    # X_1's wrist is the planned command when the batch has one (PolicyConfig.future_source = "plan")
    assert "fut.wrist_pos_plan" in batch
    assert torch.allclose(dec["wrist_pos"], batch["fut.wrist_pos_plan"], atol=1e-5)
    assert torch.allclose(dec["wrist_rot6d"], batch["fut.wrist_rot6d_plan"], atol=1e-5)
    assert torch.allclose(dec["a_hand"], batch["fut.a_hand_plan"], atol=1e-5)


def test_plan_increments_ignore_a_steady_tracking_offset(fitted):
    """X_1 (future_source="plan") is the plan's increment from the current command, so a constant offset
    between command and measurement does not enter it."""
    _, batch = fitted("policy")
    f1 = features.policy_fields(batch)
    shifted = dict(batch)
    for pre in ("hist.", "fut."):
        shifted[pre + "wrist_pos_plan"] = batch[pre + "wrist_pos_plan"] + torch.tensor([0.0, 0.0, -0.004])
        shifted[pre + "a_hand_plan"] = batch[pre + "a_hand_plan"] + 0.05
    f2 = features.policy_fields(shifted)
    assert torch.allclose(f1["x1"], f2["x1"], atol=1e-5)

"""The canonical object frame the networks see, and its inverse (batched torch).

Every input and output of the three networks is expressed in the frame of the object at the *current*
frame (the last history frame, or contact time for the contact policy): origin at the object's
(x, y) on the table, z up (table height kept), x along the object's yaw. The map from the table frame is

    p_c = Rz(-yaw_0) (p - [x_0, y_0, 0]),     R_c = Rz(-yaw_0) R,     yaw_c = yaw - yaw_0

so a push learned at one table position and heading applies at any other. Yaw differences are *not*
wrapped: the schema's yaws are unwrapped along an episode, and a target 190 degrees away stays 190.

Shapes: ``origin`` (B, 2) metres, ``yaw`` (B,) radians; point arrays (B, ..., 3); 6-D rotations
(B, ..., 6) are the first two columns of the rotation matrix (``hardware.geometry.mat_to_rot6d``).
"""

from __future__ import annotations

import torch


def _expand(v: torch.Tensor, like: torch.Tensor, trailing: int) -> torch.Tensor:
    """``v`` (B, *k) broadcast against ``like`` (B, ..., *k...) keeping ``trailing`` last axes of ``v``."""
    extra = like.dim() - v.dim()
    if trailing:
        shape = (v.shape[0], *([1] * extra), *v.shape[1:])
    else:
        shape = (v.shape[0], *([1] * extra))
    return v.reshape(shape)


def rotate_xy(xy: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
    """Rotate (B, ..., 2) vectors by ``yaw`` (B,) counter-clockwise."""
    c = _expand(torch.cos(yaw), xy[..., 0], 0)
    s = _expand(torch.sin(yaw), xy[..., 0], 0)
    x, y = xy[..., 0], xy[..., 1]
    return torch.stack([c * x - s * y, s * x + c * y], dim=-1)


def points_to_canon(p: torch.Tensor, origin: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
    """Table-frame points (B, ..., 3) -> canonical frame."""
    o = _expand(origin, p[..., :2], 1)
    return torch.cat([rotate_xy(p[..., :2] - o, -yaw), p[..., 2:]], dim=-1)


def points_from_canon(p: torch.Tensor, origin: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
    """Inverse of :func:`points_to_canon`."""
    o = _expand(origin, p[..., :2], 1)
    return torch.cat([rotate_xy(p[..., :2], yaw) + o, p[..., 2:]], dim=-1)


def rot6d_rotate_z(r6: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
    """Left-multiply the rotation ``r6`` (B, ..., 6) by Rz(yaw): both stored columns rotate."""
    a = torch.cat([rotate_xy(r6[..., 0:2], yaw), r6[..., 2:3]], dim=-1)
    b = torch.cat([rotate_xy(r6[..., 3:5], yaw), r6[..., 5:6]], dim=-1)
    return torch.cat([a, b], dim=-1)


def pose2d_to_canon(pose: torch.Tensor, origin: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
    """Planar poses (B, ..., 3) = (x, y, yaw) -> canonical (x_c, y_c, yaw - yaw_0)."""
    o = _expand(origin, pose[..., :2], 1)
    return torch.cat([rotate_xy(pose[..., :2] - o, -yaw), pose[..., 2:3] - _expand(yaw, pose[..., 2], 0)[..., None]],
                     dim=-1)


def pose2d_from_canon(pose: torch.Tensor, origin: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
    o = _expand(origin, pose[..., :2], 1)
    return torch.cat([rotate_xy(pose[..., :2], yaw) + o, pose[..., 2:3] + _expand(yaw, pose[..., 2], 0)[..., None]],
                     dim=-1)


def rot6d_to_matrix(r6: torch.Tensor) -> torch.Tensor:
    """(..., 6) -> (..., 3, 3) by Gram-Schmidt (columns x, y, z)."""
    a, b = r6[..., 0:3], r6[..., 3:6]
    x = torch.nn.functional.normalize(a, dim=-1)
    y = torch.nn.functional.normalize(b - (x * b).sum(-1, keepdim=True) * x, dim=-1)
    return torch.stack([x, y, torch.cross(x, y, dim=-1)], dim=-1)


def matrix_to_rot6d(R: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) -> (..., 6): the first two columns."""
    return torch.cat([R[..., :, 0], R[..., :, 1]], dim=-1)


def relative_rot6d(r6_ref: torch.Tensor, r6: torch.Tensor) -> torch.Tensor:
    """The rotation ``R_ref^T R`` as 6-D: ``r6`` seen from the frame ``r6_ref`` (broadcasting)."""
    return matrix_to_rot6d(rot6d_to_matrix(r6_ref).transpose(-1, -2) @ rot6d_to_matrix(r6))


def compose_rot6d(r6_ref: torch.Tensor, r6_rel: torch.Tensor) -> torch.Tensor:
    """Inverse of :func:`relative_rot6d`: ``R_ref R_rel`` as 6-D (orthonormalised)."""
    return matrix_to_rot6d(rot6d_to_matrix(r6_ref) @ rot6d_to_matrix(r6_rel))

"""The target the networks are shown (paper: ``P_target, omega_target``), which is not always the goal.

Two adjustments keep what the networks see inside what they were trained on while the success checks
keep measuring against the goal itself (:class:`~.config.MoveConfig`):

* **yaw look-ahead** - the shown yaw is at most ``target_yaw_lookahead_rad`` from the object's current
  yaw, a target that advances as the object turns;
* **residual floor** - near the goal a component (position, yaw) still outside ``success_margin`` of its
  tolerance is shown at least ``min_shown_residual_m`` / ``min_shown_turn_rad`` away, along the true
  residual: the learned motion shrinks with the distance left.
"""

from __future__ import annotations

import math

import numpy as np

from hardware.geometry import Pose2D, wrap_angle

from ..move_goal import Tolerance
from .config import MoveConfig

__all__ = ["shown_target"]


def shown_target(pose: np.ndarray, towards: Pose2D, yaw_free: bool, tol: Tolerance, cfg: MoveConfig,
                 yaw_lookahead_rad: float = math.inf) -> np.ndarray:
    """(3,) float32: the target (x, y, yaw) shown to the networks with the object at ``pose`` (x, y, yaw)
    on its way ``towards`` a pose (the goal's, or a waypoint's): the yaw at most ``yaw_lookahead_rad`` ahead
    (none with ``yaw_free``), and a residual still outside ``success_margin`` of the tolerance ``tol`` at
    least ``min_shown_residual_m`` / ``min_shown_turn_rad``."""
    x, y, yaw = (float(v) for v in pose[:3])
    dx, dy = towards.x - x, towards.y - y
    dist = math.hypot(dx, dy)
    if cfg.success_margin * tol.pos_m < dist < cfg.min_shown_residual_m:
        dx, dy = dx * cfg.min_shown_residual_m / dist, dy * cfg.min_shown_residual_m / dist
    dyaw = 0.0 if yaw_free else wrap_angle(towards.yaw - yaw)
    if cfg.success_margin * tol.yaw_rad < abs(dyaw) < cfg.min_shown_turn_rad:
        dyaw = math.copysign(cfg.min_shown_turn_rad, dyaw)
    if math.isfinite(yaw_lookahead_rad):
        dyaw = max(-yaw_lookahead_rad, min(yaw_lookahead_rad, dyaw))
    return np.array([x + dx, y + dy, yaw + dyaw], dtype=np.float32)

"""The stop checks of a push segment: each looks at one observation and the segment's state, updates what
it remembers, and says whether (and how) the push ends (:data:`~.state.PushOutcome`) or None.

:data:`CHECKS` runs them in order after the slip check and the steering update of
:meth:`~.push.PushLoop.step`; the first that ends the push decides the outcome.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..motion import CONTROL_PERIOD_S
from ..move_goal import pose_errors
from ..observation import Observation
from .config import MoveConfig
from .state import PushOutcome, PushState

__all__ = ["CHECKS", "Check", "check_contact", "check_object_lost", "check_progress", "check_slip", "check_success",
           "check_table_edge", "check_tilt", "check_trajectory_end", "progress_distance", "slipping", "tilt_outcome"]

Check = Callable[[PushState, Observation, MoveConfig, float], PushOutcome | None]
"""``check(state, obs, config, now_s)``: the outcome that ends the push, or None to go on."""

YAW_PROGRESS_M_PER_RAD = 0.1
"""Progress and slip measures weigh a radian of turn like 10 cm of travel."""


def progress_distance(pos_err_m: float, yaw_err_rad: float) -> float:
    """How far an object is from a pose: position error plus ``YAW_PROGRESS_M_PER_RAD`` per radian."""
    return pos_err_m + YAW_PROGRESS_M_PER_RAD * yaw_err_rad


def slipping(window: np.ndarray, cfg: MoveConfig) -> bool:
    """Whether the fingers slide along the object instead of moving it: over ``window`` (n, 5) - wrist x, y
    and object x, y, yaw per frame, oldest first - the wrist travelled more than ``max_slip_m`` and the
    object followed less than ``slip_follow_ratio`` of it."""
    wrist = float(np.linalg.norm(window[-1, :2] - window[0, :2]))
    obj = float(np.linalg.norm(window[-1, 2:4] - window[0, 2:4])) + YAW_PROGRESS_M_PER_RAD * abs(
        float(window[-1, 4] - window[0, 4]))
    return wrist > cfg.max_slip_m and obj < cfg.slip_follow_ratio * wrist


def tilt_outcome(tilt_rad: float, cfg: MoveConfig) -> PushOutcome | None:
    """"toppled" past ``topple_tilt_deg``, "tilting" past ``tilt_backoff_deg``, else None."""
    tilt = math.degrees(tilt_rad)
    if tilt > cfg.topple_tilt_deg:
        return "toppled"
    if tilt > cfg.tilt_backoff_deg:
        return "tilting"
    return None


def check_slip(s: PushState, obs: Observation, cfg: MoveConfig, now_s: float) -> PushOutcome | None:
    s.window.append(np.concatenate([obs.wrist_pos[:2], obs.obj_pose]))
    return "slipped" if slipping(np.asarray(s.window), cfg) else None


def check_object_lost(s: PushState, obs: Observation, cfg: MoveConfig, now_s: float) -> PushOutcome | None:
    """The tracker has not seen the object for ``object_lost_contact_s`` while a finger touches it (its
    dead-reckoned pose is used until then), or for ``object_lost_s`` without contact (the last pose)."""
    s.lost_s = s.lost_s + CONTROL_PERIOD_S if obs.object_lost else 0.0
    limit_s = cfg.object_lost_contact_s if obs.in_contact.any() else cfg.object_lost_s
    return "object_lost" if s.lost_s >= limit_s else None


def check_tilt(s: PushState, obs: Observation, cfg: MoveConfig, now_s: float) -> PushOutcome | None:
    return tilt_outcome(obs.obj_tilt_rad, cfg)


def check_success(s: PushState, obs: Observation, cfg: MoveConfig, now_s: float) -> PushOutcome | None:
    """The mean of the recent poses within ``success_margin`` of the tolerances, or within the tolerances
    for ``hold_s`` (a held, stale pose proves nothing: no mean while the latest pose is lost)."""
    s.recent.push(obs)
    mean_pose = s.recent.mean()
    pos_err, yaw_err = (math.inf, math.inf) if mean_pose is None else s.run.goal.errors(mean_pose)
    if not s.tolerance.holds(pos_err, yaw_err):
        s.within_since, s.run.success_s = None, None
        return None
    if s.within_since is None:
        s.within_since, s.run.success_s = now_s, now_s
    if s.tolerance.holds(pos_err, yaw_err, cfg.success_margin) or now_s - s.within_since >= cfg.hold_s:
        return "success"
    return None


def check_contact(s: PushState, obs: Observation, cfg: MoveConfig, now_s: float) -> PushOutcome | None:
    """No finger in contact for ``lost_contact_s``."""
    s.no_contact_s = 0.0 if obs.in_contact.any() else s.no_contact_s + CONTROL_PERIOD_S
    return "lost_contact" if s.no_contact_s >= cfg.lost_contact_s else None


def check_progress(s: PushState, obs: Observation, cfg: MoveConfig, now_s: float) -> PushOutcome | None:
    """No progress of ``stall_progress_m`` towards the waypoint (while it is ahead) or the goal for
    ``stall_s``."""
    run = s.run
    s.error_m = progress_distance(*run.goal.errors(obs.obj_pose2d))
    progress = progress_distance(*pose_errors(obs.obj_pose2d, run.waypoint)) if s.via_waypoint else s.error_m
    if progress < s.best_progress - cfg.stall_progress_m:
        s.best_progress, s.last_progress_s = progress, now_s
    elif now_s - s.last_progress_s > cfg.stall_s:
        return "stalled"
    return None


def check_table_edge(s: PushState, obs: Observation, cfg: MoveConfig, now_s: float) -> PushOutcome | None:
    """The object's footprint reaches ``table_edge_m`` past the table's edge (a goal is always on the table:
    the push overshot, and the next step may push it off)."""
    if s.footprint_local is None or s.table_half_m is None:
        return None
    outline = obs.obj_pose2d.transform_points(s.footprint_local)
    over = np.max(np.abs(outline) - s.table_half_m)
    return "leaving_table" if over > cfg.table_edge_m else None


def check_trajectory_end(s: PushState, obs: Observation, cfg: MoveConfig, now_s: float) -> PushOutcome | None:
    """The planner has nothing after its last chunk (a replayed trajectory ended)."""
    return "trajectory_end" if s.plan is not None and s.plan.finished and s.k >= s.plan.horizon else None


CHECKS: tuple[Check, ...] = (check_object_lost, check_tilt, check_table_edge, check_success, check_contact,
                             check_progress, check_trajectory_end)
"""The checks after steering, in the order they run."""

"""Small motion primitives shared by skills: blocking wrist moves at the control rate, retreats.

All of them command through the interfaces and advance time with ``rig.clock.sleep`` (which steps the
physics in simulation and waits on hardware), and call ``ctx.step`` every control step, so they are
cancellable and emit telemetry.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from hardware.control import CONTROL_PERIOD_S
from hardware.geometry import Pose3D
from hardware.rig import Rig

from .base import SkillContext


def move_wrist(rig: Rig, ctx: SkillContext, target: Pose3D, timeout_s: float, tol_m: float = 0.004,
               hand_targets_rad: np.ndarray | None = None, stop: bool = True,
               abort: Callable[[], bool] | None = None, tol_rad: float | None = None) -> bool:
    """Drive the wrist to ``target`` (one servo target; the arm's speed limits shape the motion) and
    wait until it arrives within ``tol_m`` (and ``tol_rad`` of its orientation, where given; with
    ``stop``, it has also stopped; without, the next move blends in) or ``timeout_s`` passes. Returns
    whether it arrived. ``abort`` is asked every control step; when it says so, the wrist holds where it
    is and the move ends (not arrived)."""
    if hand_targets_rad is not None:
        rig.hand.command_positions(hand_targets_rad)
    target = rig.arm.command_wrist_pose(target)  # what was applied: an arm may clamp a target it cannot reach
    t_end = rig.clock.now() + timeout_s
    while rig.clock.now() < t_end:
        rig.clock.sleep(CONTROL_PERIOD_S)
        state = rig.arm.read_state()
        ctx.step(wrist_pos=state.wrist_pose.position.tolist())
        if abort is not None and abort():
            rig.arm.command_wrist_pose(state.wrist_pose)
            return False
        if (not stop or not state.moving) and np.linalg.norm(state.wrist_pose.position - target.position) <= tol_m \
                and (tol_rad is None or state.wrist_pose.rotation_angle_to(target) <= tol_rad):
            return True
    return False


def lift_wrist(rig: Rig, ctx: SkillContext, height_m: float, timeout_s: float = 3.0) -> bool:
    """Raise the wrist straight up by ``height_m`` (clamped to the workspace top)."""
    pose = rig.arm.read_state().wrist_pose
    top = rig.arm.workspace.upper_m[2]
    z = min(float(pose.position[2]) + height_m, top - 1e-3)
    return move_wrist(rig, ctx, Pose3D(np.array([pose.position[0], pose.position[1], z]), pose.quat), timeout_s)


UNCOVER_M = 0.2
"""How far (m) from where an unseen object was last seen the hand moves aside (:func:`step_aside`) so that
it no longer hides the object from the cameras: the default of every skill's and the executor's look aside."""
HAND_CLEARANCE_M = 0.15
"""A camera's line of sight passing closer than this to the hand's centre counts as blocked by the hand."""
HAND_DROP_M = 0.08
"""The hand's centre sits this far below the wrist (fingers down)."""


def _blocked(hand_m: np.ndarray, point_m: np.ndarray, viewpoints_m: np.ndarray) -> float:
    """How much the hand at ``hand_m`` (3,) intrudes on the lines of sight from ``viewpoints_m`` (K, 3) to
    ``point_m`` (3,): the sum over the cameras of how far inside ``HAND_CLEARANCE_M`` of the line it is (m)."""
    total = 0.0
    for cam in viewpoints_m:
        seg = point_m - cam
        t = float(np.clip((hand_m - cam) @ seg / max(float(seg @ seg), 1e-12), 0.0, 1.0))
        total += max(0.0, HAND_CLEARANCE_M - float(np.linalg.norm(cam + t * seg - hand_m)))
    return total


def step_aside(rig: Rig, ctx: SkillContext, point_xy: np.ndarray, distance_m: float, timeout_s: float = 3.0) -> bool:
    """Move the wrist horizontally, at its height, to ``distance_m`` from ``point_xy`` (table frame, m):
    of eight directions around the point (within the workspace), the one whose hand blocks the tracker's
    lines of sight to the point least (:attr:`~hardware.interfaces.ObjectTracker.viewpoints_m`; ties, and
    trackers without viewpoints: the one nearest the hand's way out, straight away from the point)."""
    pose = rig.arm.read_state().wrist_pose
    xy = np.asarray(point_xy, dtype=float)
    ws = rig.arm.workspace
    lo, hi = np.asarray(ws.lower_m) + 1e-3, np.asarray(ws.upper_m) - 1e-3
    viewpoints = np.asarray(rig.tracker.viewpoints_m, dtype=float).reshape(-1, 3)
    point = np.array([xy[0], xy[1], 0.0])
    away = pose.position[:2] - xy
    best, best_key = None, None
    for a in np.linspace(0.0, 2.0 * np.pi, 8, endpoint=False):
        u = np.array([np.cos(a), np.sin(a)])
        target = np.clip(np.array([*(xy + distance_m * u), pose.position[2]]), lo, hi)
        hand = target - np.array([0.0, 0.0, HAND_DROP_M])
        key = (round(_blocked(hand, point, viewpoints), 3), -float(u @ away))
        if best_key is None or key < best_key:
            best, best_key = target, key
    return move_wrist(rig, ctx, Pose3D(best, pose.quat), timeout_s, tol_m=0.01)


def settle(rig: Rig, ctx: SkillContext, duration_s: float) -> None:
    """Hold still for ``duration_s`` (commands unchanged)."""
    t_end = rig.clock.now() + duration_s
    while rig.clock.now() < t_end - 1e-9:
        rig.clock.sleep(CONTROL_PERIOD_S)
        ctx.step()

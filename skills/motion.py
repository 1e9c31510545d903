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
               abort: Callable[[], bool] | None = None) -> bool:
    """Drive the wrist to ``target`` (one servo target; the arm's speed limits shape the motion) and
    wait until it arrives within ``tol_m`` (and, with ``stop``, has stopped; without, the next move
    blends in) or ``timeout_s`` passes. Returns whether it arrived. ``abort`` is asked every control
    step; when it says so, the wrist holds where it is and the move ends (not arrived)."""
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
        if (not stop or not state.moving) and np.linalg.norm(state.wrist_pose.position - target.position) <= tol_m:
            return True
    return False


def lift_wrist(rig: Rig, ctx: SkillContext, height_m: float, timeout_s: float = 3.0) -> bool:
    """Raise the wrist straight up by ``height_m`` (clamped to the workspace top)."""
    pose = rig.arm.read_state().wrist_pose
    top = rig.arm.workspace.upper_m[2]
    z = min(float(pose.position[2]) + height_m, top - 1e-3)
    return move_wrist(rig, ctx, Pose3D(np.array([pose.position[0], pose.position[1], z]), pose.quat), timeout_s)


def settle(rig: Rig, ctx: SkillContext, duration_s: float) -> None:
    """Hold still for ``duration_s`` (commands unchanged)."""
    t_end = rig.clock.now() + duration_s
    while rig.clock.now() < t_end - 1e-9:
        rig.clock.sleep(CONTROL_PERIOD_S)
        ctx.step()

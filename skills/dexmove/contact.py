"""Establishing contact (paper Sec. 4.1, Appx. A.3.2): perceive, choose a contact pose, go there.

1. **perceive** - the object cloud D (:func:`skills.perception_source.object_cloud`) and the other objects'
   points (to keep the transit above them);
2. **choose** - K candidates from the contact policy for the shown target, the feasible one
   (:func:`~.candidates.pick_contact`), its posture through the self-collision filter; when even that one
   leaves the hand no room beside a neighbour (:func:`~.candidates.crowding`) the run ends ``crowded``;
3. **transit** - up and across, above the objects near the path, to a waypoint above the contact pose;
4. **descend** - onto the contact pose, stopping early when the object tips (the hand came down on it) or
   the fingers are pressed back (they are on it already);
5. **close in** - when no finger touches, the guarded approach moves the hand horizontally towards the
   object until one does.
"""

from __future__ import annotations

import math

import numpy as np

from dexmove.hand_model import kinematic_hand
from hardware.errors import ObjectNotVisibleError
from hardware.geometry import Pose3D, mat_to_rot6d
from hardware.rig import Rig
from hardware.scene.polygon import near_polyline

from ..base import CROWDED_REASON, SkillContext
from ..motion import move_wrist, step_aside
from ..move_goal import tolerance
from ..observation import Observation, Observer
from ..perception_source import neighbours, object_cloud
from .candidates import MAX_WRIST_TO_TIP_M, approach_pose, crowding, pick_contact
from .config import MoveConfig
from .hand_safety import HandSafety
from .planners import ContactPlanner
from .push import PushLoop
from .recorder import PushRecorder
from .state import ContactOutcome, RunState

__all__ = ["ContactStep", "NEIGHBOUR_REACH_M", "close_in", "transit"]

NEIGHBOUR_REACH_M = 0.15
"""A neighbour this close to the wrist's transit path (horizontally, m) is under the spread hand."""
TIP_OVER_OBJECT_M = 0.01
"""A fingertip this close (horizontally, m) to the object's nearest point is over it, not beside it."""


class ContactStep:
    """Establishes contact for a push (see the module docstring)."""

    def __init__(self, config: MoveConfig, planner: ContactPlanner, push: PushLoop, safety: HandSafety,
                 recorder: PushRecorder | None = None):
        self.config, self.planner, self.push, self.safety, self.recorder = config, planner, push, safety, recorder

    def run(self, rig: Rig, ctx: SkillContext, name: str, observer: Observer, run: RunState) -> ContactOutcome:
        """"ok" (in contact, or as close as the guarded approach got), "none" (no feasible contact pose, none
        that leaves the hand room beside the neighbours, or the cameras see too little of the object even with
        the hand moved aside) or "tilting" (the descent tipped
        the object past ``tilt_backoff_deg``)."""
        cfg = self.config
        ctx.phase("perceive")
        try:
            obs, cloud = self._perceive(rig, ctx, name, observer, cfg.seed + run.recoveries)
        except ObjectNotVisibleError as e:  # not a device fault: the run fails, the robot is not stopped
            run.reason = f"object_lost: the cameras see too little of {name!r} even with the hand aside ({e})"
            return "none"
        ctx.emit("info", object=name, cloud=cloud)  # the cloud D the contact policy sees, for recordings
        towards = run.towards(obs.obj_pose2d, cfg.swing_reach_m)
        tol = tolerance(run.start, run.goal.pose, cfg.success_rule)
        target = self.push.shown(obs.obj_pose, towards, run.goal, tol)
        ctx.phase("contact")
        cands = self.planner.propose(cloud, obs.obj_pose.astype(np.float32), target, cfg.contact_candidates,
                                     seed=cfg.seed + 101 * run.recoveries)
        bind = getattr(self.push.policy, "set_object", None)
        if bind is not None:  # planners that use the object's shape (replan) get the cloud
            bind(cloud, obs.obj_pose.astype(np.float32))
        around = neighbours(rig, name, seed=cfg.seed + run.recoveries)
        swept = around.swept_down()  # the hand comes down vertically onto the contact pose
        choice = pick_contact(rig, cands, cfg, cloud, swept.points, carry=(obs.obj_pose2d, towards),
                              fragile=swept.fragile)
        if choice is None:
            run.reason = "no feasible contact pose among the contact policy's candidates"
            return "none"
        blocking = crowding(choice, swept, cfg) if cfg.refuse_crowded else ()
        if blocking:
            run.reason, run.crowded_by = CROWDED_REASON, blocking
            ctx.emit("warning", message=f"no contact the policy proposes leaves the hand room beside "
                     f"{', '.join(blocking)}: the hand does not come down")
            return "none"
        a_hand, pose = self.safety.filter(choice.a_hand), choice.wrist_pose
        if self.recorder is not None:
            self.recorder.contact(cloud, np.concatenate([a_hand, mat_to_rot6d(pose.rotation), pose.position]))
        above = approach_pose(pose, cfg)
        if cfg.transit_clearance_m is not None and len(cloud):
            transit(rig, ctx, above, _clear_height(rig, cloud, around.points, above) + cfg.transit_clearance_m, a_hand)
        move_wrist(rig, ctx, above, timeout_s=8.0, tol_m=0.01, hand_targets_rad=a_hand)
        rig.tactile.reset_reference()  # nothing touches the sensors above the object
        return self._descend(rig, ctx, observer, cloud, pose)

    def _perceive(self, rig: Rig, ctx: SkillContext, name: str, observer: Observer,
                  seed: int) -> tuple[Observation, np.ndarray]:
        """The observation and the object cloud D (N, 3); where the cameras see too little of the object
        (the lifted hand over a low object hides it), the hand moves ``uncover_m`` aside
        (:func:`~skills.motion.step_aside`, out of the cameras' lines of sight) and they look again."""
        obs = observer.read()
        try:
            return obs, object_cloud(rig, name, obs, seed=seed)
        except ObjectNotVisibleError as e:
            ctx.emit("info", message=f"the cameras see too little of {name!r} ({e}): moving the hand aside")
        step_aside(rig, ctx, obs.obj_pose[:2], self.config.uncover_m)
        obs = observer.read()
        return obs, object_cloud(rig, name, obs, seed=seed)

    def _descend(self, rig: Rig, ctx: SkillContext, observer: Observer, cloud: np.ndarray,
                 pose: Pose3D) -> ContactOutcome:
        cfg = self.config

        def tipping() -> bool:  # the hand is coming down on the object
            return math.degrees(observer.read().obj_tilt_rad) > cfg.tilt_backoff_deg

        lag0 = _joint_lag(rig)

        def pressed_back() -> bool:  # the fingers have met the object on the way down
            return float(np.max(_joint_lag(rig) - lag0)) > cfg.descent_block_rad

        move_wrist(rig, ctx, pose, timeout_s=3.0, tol_m=0.004, abort=lambda: tipping() or pressed_back())
        if tipping():
            return "tilting"
        if pressed_back():
            short = float(rig.arm.read_state().wrist_pose.position[2] - pose.position[2])
            ctx.emit("info", message=f"the fingers met the object {short * 100:.1f} cm above the contact pose: "
                     "the descent stops there")
        if cfg.guarded_approach_m > 0 and len(cloud):
            close_in(rig, ctx, observer, cloud, cfg)
        return "ok"


def _clear_height(rig: Rig, cloud: np.ndarray, neighbours: np.ndarray, above: Pose3D) -> float:
    """Wrist height (m) at which the fingers pass over the object and the neighbours near the path there."""
    top = float(np.max(cloud[:, 2]))
    if len(neighbours):
        here = rig.arm.read_state().wrist_pose.position
        near = near_polyline(neighbours[:, :2], np.stack([here[:2], above.position[:2]]), NEIGHBOUR_REACH_M)
        top = max(top, float(np.max(neighbours[near, 2], initial=0.0)))
    return top + MAX_WRIST_TO_TIP_M


TRANSIT_TURN_TOL_RAD = math.radians(3.0)
"""The hand turns to the approach orientation at the transit height, to within this (rad), before it comes
down: a hand still turning lower down sweeps its fingers through the object's top."""
TRANSIT_HEIGHT_HALVINGS = 5
"""Halvings of the way down from a transit height the arm cannot hold to the approach pose (:func:`transit`)."""


def _at(pose: Pose3D, z_m: float) -> Pose3D:
    return Pose3D(np.array([pose.position[0], pose.position[1], z_m]), pose.quat)


def _held_height(rig: Rig, poses: tuple[Pose3D, ...], z_m: float, floor_m: float) -> float:
    """The highest wrist height in [``floor_m``, ``z_m``] (m) at which the arm holds every pose of ``poses``
    (their x, y and orientation) - ``z_m`` itself on an arm that reaches it, else found by halving the way
    down to ``floor_m`` (an arm at the edge of its reach may not hold the hand high over the object)."""
    def held(z: float) -> bool:
        return all(rig.arm.reachable(_at(p, z)) for p in poses)

    if held(z_m):
        return z_m
    lo, hi = floor_m, z_m
    for _ in range(TRANSIT_HEIGHT_HALVINGS):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if held(mid) else (lo, mid)
    return lo


def transit(rig: Rig, ctx: SkillContext, above: Pose3D, clear_z_m: float,
            hand_targets_rad: np.ndarray | None = None) -> None:
    """Reach the point ``clear_z_m`` (m, wrist height, clamped to the workspace top and to what the arm can
    hold there) over ``above``: straight up from here where the wrist is lower, then across at that height,
    where the hand takes ``above``'s orientation (within ``TRANSIT_TURN_TOL_RAD``) and the finger posture
    ``hand_targets_rad`` (16,) rad before the way down."""
    here = rig.arm.read_state().wrist_pose
    z = min(clear_z_m, rig.arm.workspace.upper_m[2] - 1e-3)
    floor = above.position[2]
    if z <= floor + 1e-3:
        return  # the waypoint itself is high enough; the straight move stays above the object
    held = _held_height(rig, (here, above), z, max(floor, min(here.position[2], z)))
    if held < z - 1e-3:
        ctx.emit("info", message=f"transit at {held * 100:.0f} cm instead of {z * 100:.0f} cm: the arm cannot hold "
                 "the hand higher there")
        z = held
    if z <= floor + 1e-3:
        return
    if here.position[2] < z - 0.005:  # the corners of the path blend: no stop until the waypoint
        move_wrist(rig, ctx, _at(here, z), timeout_s=3.0, tol_m=0.015, stop=False)
    move_wrist(rig, ctx, _at(above, z), timeout_s=8.0, tol_m=0.02, stop=False, hand_targets_rad=hand_targets_rad,
               tol_rad=TRANSIT_TURN_TOL_RAD)


def close_in(rig: Rig, ctx: SkillContext, observer: Observer, cloud: np.ndarray, cfg: MoveConfig) -> bool:
    """The guarded approach (``guarded_approach_m``): whether a finger touches the object at the end."""
    obs = observer.read()
    if obs.in_contact.any():
        return True
    here = rig.arm.read_state().wrist_pose
    hand = kinematic_hand()
    tips = hand.tips(hand.qpos_of(here, obs.a_hand))  # (4, 3)
    pts = np.asarray(cloud, float)
    gaps = np.linalg.norm(pts[None] - tips[:, None], axis=2)  # (4, N)
    f, j = np.unravel_index(int(np.argmin(gaps)), gaps.shape)
    nearest = pts[j, :2] - tips[f, :2]  # the fingertip nearest the object towards its nearest point
    dist = float(np.linalg.norm(nearest))
    if dist < TIP_OVER_OBJECT_M:  # over the object, not beside it: moving sideways would not help
        return False
    ctx.emit("info", message=f"no finger touches the object after the descent: closing in (up to "
             f"{cfg.guarded_approach_m * 100:.0f} cm)")
    unit, moved = nearest / dist, 0.0
    start_xy = obs.obj_pose[:2].astype(float)
    while moved < cfg.guarded_approach_m - 1e-9:
        moved = min(moved + cfg.guarded_step_m, cfg.guarded_approach_m)
        pos = here.position.copy()
        pos[:2] += unit * moved
        if not rig.arm.workspace.contains(pos):
            return False
        move_wrist(rig, ctx, Pose3D(pos, here.quat), timeout_s=1.0, tol_m=0.002)
        now = observer.read()
        if now.in_contact.any():
            return True
        if not now.object_lost and float(np.linalg.norm(now.obj_pose[:2] - start_xy)) >= cfg.guarded_stop_moved_m:
            ctx.emit("info", message="the object moved while closing in: a finger touches it outside the "
                     "sensor's gel; the approach stops")
            return True
    return False


def _joint_lag(rig: Rig) -> np.ndarray:
    """(16,) rad: how far each measured hand joint is from its target."""
    state = rig.hand.read_state()
    return np.abs(np.asarray(state.positions_rad, float) - np.asarray(state.targets_rad, float))

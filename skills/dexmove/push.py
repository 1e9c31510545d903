"""The push phase of the DexMove skill: a 30 Hz closed loop (paper Sec. 4.2-4.3, Fig. 10).

Each control step is four named steps (as mujoco_playground's ``step()``):

1. **observe** - one :class:`~skills.observation.Observation`; the self-collision reflex sees the measured
   posture; the history (T_p frames) and an attached recorder get the frame;
2. **check** - the slip detector, the steering update (the swing waypoint is dropped once reached; the
   target shown to the networks, :func:`~.targets.shown_target`), then :data:`~.checks.CHECKS` in order;
   the first that fires ends the segment with its :data:`~.state.PushOutcome`;
3. **plan** - when the current chunk is used up (``execute_steps``): TaFo-Net plans the forces
   ``G_{1:T_f}`` and DexMove-Policy the next T_f hand states from the history and the shown target;
4. **guard** - the chunk's next hand state must keep ``push_neighbour_clearance_m`` from the other
   objects (``near_neighbour`` ends the segment before the hand reaches them);
5. **command** - that hand state, through the self-collision filter and the reflex's offset, the wrist
   held inside the workspace; then the clock advances one period.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import replace

import numpy as np

from hardware.control import CONTROL_PERIOD_S
from hardware.geometry import Pose2D, Pose3D, mat_to_quat, rot6d_to_mat
from hardware.rig import Rig

from ..base import SkillContext
from ..move_goal import MoveGoal, Tolerance, tolerance
from ..observation import History, Observation, Observer, PoseAverage
from ..perception_source import neighbours
from .candidates import hand_keeps_clear
from .checks import CHECKS, check_slip
from .config import MoveConfig
from .hand_safety import HandSafety
from .planners import ForcePlanner, MotionPolicy
from .recorder import PushRecorder
from .state import PushOutcome, PushState, RunState
from .targets import shown_target

__all__ = ["PushLoop"]

WORKSPACE_INSET_M = 1e-3
"""A predicted wrist position past the workspace is held this far inside it (the arm would refuse it)."""
NEIGHBOUR_REACH_M = 0.3
"""The guard tests the points of other objects within this planar distance of the commanded wrist (m): the
hand reaches less far from it."""


class PushLoop:
    """Runs push segments with the given force planner and motion policy (see the module docstring)."""

    def __init__(self, config: MoveConfig, force: ForcePlanner, policy: MotionPolicy, safety: HandSafety,
                 recorder: PushRecorder | None = None):
        self.config, self.force, self.policy, self.safety, self.recorder = config, force, policy, safety, recorder

    def run(self, rig: Rig, ctx: SkillContext, observer: Observer, run: RunState, deadline_s: float) -> PushOutcome:
        """Push until a check ends the segment or the clock reaches ``deadline_s``."""
        ctx.phase("push")
        state = self.start(rig, run)
        while rig.clock.now() < deadline_s:
            obs = self.observe(state, observer)
            outcome = self.check(state, obs, rig.clock.now())
            if outcome is not None:
                return outcome
            self.plan(state, run)
            cmd = self.next_command(state)
            outcome = self.guard(state, cmd)
            if outcome is not None:
                return outcome
            self.command(rig, ctx, state, obs, cmd)
        return "timeout"

    def start(self, rig: Rig, run: RunState) -> PushState:
        cfg = self.config
        ws = rig.arm.workspace
        return PushState(
            run=run, tolerance=tolerance(run.start, run.goal.pose, cfg.success_rule),
            via_waypoint=run.waypoint is not None, history=History(cfg.history),
            recent=PoseAverage(max(1, cfg.pose_filter_frames)),
            window=deque(maxlen=max(2, int(round(cfg.slip_window_s / CONTROL_PERIOD_S)))),
            ws_lo=np.asarray(ws.lower_m, float) + WORKSPACE_INSET_M, ws_hi=np.asarray(ws.upper_m, float) - WORKSPACE_INSET_M,
            last_progress_s=rig.clock.now(),
            neighbours=(neighbours(rig, run.goal.object, seed=cfg.seed + run.recoveries)
                        if cfg.push_neighbour_clearance_m is not None else None),
            footprint_local=None if rig.scene is None else rig.scene.object(run.goal.object).local_footprint(),
            table_half_m=None if rig.scene is None else np.asarray(rig.scene.table.half_extents, float),
        )

    def observe(self, s: PushState, observer: Observer) -> Observation:
        obs = observer.read()
        s.abduction = self.safety.reflex(obs.a_hand, s.abduction)
        s.history.push(obs)
        if self.recorder is not None:
            # the training label is the planner's command: the self-collision filter and reflex are applied
            # on top at execution, for the learned policy as for the expert
            self.recorder.step(obs if s.planned_cmd is None else replace(obs, a_hand_cmd=s.planned_cmd))
        return obs

    def check(self, s: PushState, obs: Observation, now_s: float) -> PushOutcome | None:
        cfg = self.config
        outcome = check_slip(s, obs, cfg, now_s)
        if outcome is not None:
            return outcome
        self.steer(s, obs, now_s)
        for check in CHECKS:
            outcome = check(s, obs, cfg, now_s)
            if outcome is not None:
                return outcome
        return None

    def steer(self, s: PushState, obs: Observation, now_s: float) -> None:
        """Where the networks are sent this step (the waypoint is dropped once reached) and the step counts."""
        cfg, run = self.config, s.run
        towards = run.towards(obs.obj_pose2d, cfg.swing_reach_m)
        if s.via_waypoint and run.waypoint is None:  # reached: progress counts towards the goal from now on
            s.via_waypoint, s.best_progress, s.last_progress_s = False, math.inf, now_s
        s.target = self.shown(obs.obj_pose, towards, run.goal, s.tolerance, cfg.target_yaw_lookahead_rad)
        run.steps += 1
        run.contact_frames += obs.in_contact

    def shown(self, pose: np.ndarray, towards: Pose2D, goal: MoveGoal, tol: Tolerance,
              yaw_lookahead_rad: float = math.inf) -> np.ndarray:
        """(3,) the target shown to the networks with the object at ``pose`` (x, y, yaw) on its way
        ``towards`` a pose (:func:`~.targets.shown_target`); without the residual floors while a recorder is
        attached (a recorded segment is labelled with the goal's target)."""
        cfg = self.config
        if self.recorder is not None:
            cfg = replace(cfg, min_shown_residual_m=0.0, min_shown_turn_rad=0.0)
        return shown_target(pose, towards, goal.yaw_free, tol, cfg, yaw_lookahead_rad)

    def plan(self, s: PushState, run: RunState) -> None:
        """A new chunk when the current one is used up (``execute_steps`` steps of it)."""
        if s.plan is not None and s.k < min(self.config.execute_steps, s.plan.horizon):
            return
        arrays = s.history.arrays()
        forces = self.force.plan(arrays, s.target)
        s.plan = self.policy.predict(arrays, s.target, forces, seed=self.config.seed + run.chunks)
        s.forces = np.asarray(forces, np.float32)
        if s.plan.expert is not None and self.recorder is not None and hasattr(self.recorder, "label"):
            self.recorder.label(s.plan.expert, forces)
        run.chunks += 1
        s.k = 0

    def guard(self, s: PushState, cmd: tuple[np.ndarray, Pose3D]) -> PushOutcome | None:
        """``near_neighbour`` when the next command ``cmd`` (:meth:`next_command`) brings the hand within
        ``push_neighbour_clearance_m`` of the points of another object (``fragile_clearance_m`` of its fragile
        ones) that lie within :data:`NEIGHBOUR_REACH_M` of its wrist."""
        cfg = self.config
        if cfg.push_neighbour_clearance_m is None or s.neighbours is None or not len(s.neighbours.points):
            return None
        a_hand, wrist = cmd
        pts, fragile = s.neighbours.points, s.neighbours.fragile
        near = np.linalg.norm(pts[:, :2] - wrist.position[:2], axis=1) < NEIGHBOUR_REACH_M
        qpos = np.concatenate([wrist.position, wrist.quat, a_hand])
        clear = hand_keeps_clear(qpos, pts[near], fragile[near], cfg.push_neighbour_clearance_m, cfg.fragile_clearance_m)
        return None if clear else "near_neighbour"

    def next_command(self, s: PushState) -> tuple[np.ndarray, Pose3D]:
        """The hand (16,) rad and wrist pose the next step commands: the chunk's, through the self-collision
        filter and the reflex's offset, the wrist held inside the workspace."""
        plan, k = s.plan, s.k
        quat = mat_to_quat(rot6d_to_mat(plan.wrist_rot6d[k]))
        return (self.safety.filter(plan.a_hand[k] + s.abduction),
                Pose3D(np.clip(plan.wrist_pos[k].astype(float), s.ws_lo, s.ws_hi), quat))

    def command(self, rig: Rig, ctx: SkillContext, s: PushState, obs: Observation,
                cmd: tuple[np.ndarray, Pose3D]) -> None:
        """Send ``cmd`` (:meth:`next_command`), then advance the clock one period."""
        plan, k = s.plan, s.k
        a_hand, wrist = cmd
        rig.hand.command_positions(a_hand)
        s.planned_cmd = np.asarray(plan.a_hand[k], np.float32)
        rig.arm.command_wrist_pose(wrist)
        s.k += 1
        rig.clock.sleep(CONTROL_PERIOD_S)
        ctx.step(**self.telemetry(s, obs, k))

    @staticmethod
    def telemetry(s: PushState, obs: Observation, k: int) -> dict:
        """What one executed step reports (read by user interfaces and recordings, never by the skill):
        ``obj`` (x, y, yaw) tracked, ``force_mm`` (4,) measured G, ``in_contact`` (4,), ``error_m``,
        ``tactile`` (4, 33, 4) the field V, ``wrist_pos`` (3,) measured, ``planned_force_mm`` (4,) the
        chunk's G for this step, and on a chunk's first step ``chunk``: its ``wrist_pos`` (T_f, 3) m,
        ``a_hand`` (T_f, 16) rad and ``force_mm`` (T_f, 4)."""
        out = {"obj": [float(v) for v in obs.obj_pose], "force_mm": (obs.force * 1e3).round(2).tolist(),
               "in_contact": obs.in_contact.tolist(), "error_m": s.error_m, "tactile": obs.tactile.copy(),
               "wrist_pos": np.asarray(obs.wrist_pos, float).copy()}
        if s.forces is not None and len(s.forces):
            out["planned_force_mm"] = (s.forces[min(k, len(s.forces) - 1)] * 1e3).round(3).tolist()
        if k == 0 and s.plan is not None:
            out["chunk"] = {"wrist_pos": np.asarray(s.plan.wrist_pos, float).copy(),
                            "a_hand": np.asarray(s.plan.a_hand, float).copy(),
                            "force_mm": None if s.forces is None else s.forces * 1e3}
        return out

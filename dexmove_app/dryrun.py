"""The simulated dry run (``dexmove sim dryrun``): the product on the built-in scene, and a plumbing check.

**The dry run** (:func:`run_language_dryrun`): a language command - :data:`DEFAULT_COMMAND` - parsed
against the tracked scene and carried out by the task executor with the DexMove skill (the default
skill), like ``dexmove run``. :class:`LanguageDryRun` holds the goals, each object's start and final
pose (read from the rig's tracker before and after) and the result.

**The scripted push** (:func:`run_dryrun`, ``--scripted``): a straight push through the interfaces that
exercises every role of the rig the way a skill will - tracker, arm, hand, tactile sensing, cameras, the
30 Hz clock - without any learned model: approach behind the object, descend, push it ``push_m`` away
from the robot (+x), retreat. It checks the plumbing and the physics, not the DexMove policy.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from hardware import allegro
from hardware.control import CONTROL_PERIOD_S
from hardware.errors import ConfigError
from hardware.geometry import Pose3D
from hardware.rig import Perception, Rig
from hardware.scene.schema import Scene
from skills.move_goal import is_success
from tasks import ExecutorConfig, TaskExecutor, run_command
from tasks.planner import yaw_symmetric

from .snapshots import save_camera_snapshots

DEFAULT_COMMAND = "move the large can to region 2 and the book next to it"
"""Two objects, a region and a relation, on the built-in scene; the DexMove skill moves both in about
25 s of simulated time. (The issue's "move the book to region 1 and the mouse next to it" has no
collision-free order of moves on this scene: the keyboard, the mouse and the small can block the book.)"""
MOVED_M = 0.005
"""An object whose tracked position changed more than this (m), or its yaw more than ``MOVED_RAD``, moved."""
MOVED_RAD = 0.035


@dataclass(frozen=True)
class ObjectOutcome:
    """One object of a language dry run: tracked start and final pose (x, y in m, yaw in deg), its target
    when it had one (its last goal), the errors against it and whether it got there by the paper's rule."""

    object: str
    start: tuple[float, float, float]
    final: tuple[float, float, float]
    target: tuple[float, float, float] | None = None
    pos_err_m: float | None = None
    yaw_err_deg: float | None = None
    reached: bool | None = None

    @property
    def moved_m(self) -> float:
        return float(np.hypot(self.final[0] - self.start[0], self.final[1] - self.start[1]))


@dataclass
class LanguageDryRun:
    """The outcome of :func:`run_language_dryrun`."""

    command: str
    goals: list[dict]
    """The parsed goals (``MoveGoal.to_dict``: object, x, y, yaw_deg, yaw_free, explanation)."""
    objects: list[ObjectOutcome]
    """Every goal's object, then every other object that moved."""
    success: bool
    status: str
    message: str
    skill: str
    sim_s: float
    wall_s: float
    perception: Perception = "camera"
    """Where the skill's object clouds came from (the rig's :data:`~hardware.rig.Perception`)."""

    def to_dict(self) -> dict:
        return {**asdict(self), "objects": [{**asdict(o), "moved_m": round(o.moved_m, 4)} for o in self.objects]}


def _pose_tuple(p) -> tuple[float, float, float]:
    return (round(float(p.x), 4), round(float(p.y), 4), round(math.degrees(p.yaw), 2))


def run_language_dryrun(rig: Rig, command: str = DEFAULT_COMMAND, skill: str | None = None, max_attempts: int = 3,
                        events: Callable | None = None) -> LanguageDryRun:
    """Parse ``command`` against the rig's scene and run it with ``skill`` (None: the default, DexMove).

    ``events`` receives every :class:`~tasks.executor.TaskEvent`. A command that does not parse, or has no
    collision-free plan, raises ConfigError before anything moves."""
    wall0 = time.perf_counter()
    t0 = rig.clock.now()
    names = list(rig.tracker.object_names)
    before = {n: o.pose2d for n, o in rig.tracker.read().objects.items()}
    ex = TaskExecutor(rig, ExecutorConfig(skill=skill, max_attempts=max_attempts), events)
    goals, report = run_command(rig, command, "offline", executor=ex)
    after = {n: o.pose2d for n, o in rig.tracker.read().objects.items()}
    last = {g.object: g for g in goals.goals}
    outcomes: list[ObjectOutcome] = []
    for name, g in last.items():
        if yaw_symmetric(rig.scene, name):
            g = g.model_copy(update={"yaw_free": True})
        pos_err, yaw_err = g.errors(after[name])
        outcomes.append(ObjectOutcome(name, _pose_tuple(before[name]), _pose_tuple(after[name]), _pose_tuple(g.pose),
                                      round(pos_err, 4), round(math.degrees(yaw_err), 2),
                                      bool(is_success(before[name], g, after[name]))))
    for name in names:
        if name in last:
            continue
        a, b = before[name], after[name]
        if a.distance_to(b) > MOVED_M or abs(a.yaw_error_to(b)) > MOVED_RAD:
            outcomes.append(ObjectOutcome(name, _pose_tuple(a), _pose_tuple(b)))
    return LanguageDryRun(command, [g.to_dict() for g in goals.goals], outcomes, bool(report.success),
                          str(report.status), str(report.message), str(report.skill),
                          round(rig.clock.now() - t0, 3), round(time.perf_counter() - wall0, 2), rig.perception)


@dataclass(frozen=True)
class DryRunConfig:
    object: str = "book"
    push_m: float = 0.10
    """How far to push the object along +x (m)."""
    push_speed_m_s: float = 0.08
    standoff_m: float = 0.03
    """Gap between the fingertip pads and the object's face before the push (m)."""
    tip_height_m: float = 0.015
    """Height of the fingertip cap centres above the table while pushing (m)."""
    approach_height_m: float = 0.12
    """Clearance of the fingertips above the table during the approach (m)."""


@dataclass
class DryRunResult:
    object: str
    start_xy_yaw: list[float]
    end_xy_yaw: list[float]
    displacement_m: float
    commanded_push_m: float
    duration_s: float
    control_steps: int
    contact_fraction_per_finger: list[float]
    max_depth_mm_per_finger: list[float]
    snapshots: list[str] = field(default_factory=list)

    @property
    def moved(self) -> bool:
        """The object moved at least half the commanded push."""
        return self.displacement_m >= 0.5 * self.commanded_push_m

    def to_dict(self) -> dict:
        d = asdict(self)
        d["moved"] = self.moved
        return d


Event = Callable[[str, dict], None]


def run_dryrun(rig: Rig, scene: Scene, config: DryRunConfig | None = None, on_event: Event | None = None,
               snapshot_dir: Path | None = None) -> DryRunResult:
    cfg = config or DryRunConfig()
    emit = on_event or (lambda phase, info: None)
    if cfg.object not in rig.tracker.object_names:
        raise ConfigError(f"dry run: unknown object {cfg.object!r}; objects in scene {scene.name!r}: "
                          f"{list(rig.tracker.object_names)}")
    if not 0 < cfg.push_m <= 0.4:
        raise ConfigError(f"dry run: push_m must be in (0, 0.4] m, got {cfg.push_m}")
    obj = scene.object(cfg.object)
    dt = CONTROL_PERIOD_S
    clock = rig.clock
    t_start = clock.now()
    steps = 0
    contacts = np.zeros(4)
    max_depth = np.zeros(4)

    def wait_until_reached(timeout_s: float, sense: bool = False) -> None:
        nonlocal steps
        t_end = clock.now() + timeout_s
        while clock.now() < t_end:
            clock.sleep(dt)
            steps += 1
            if sense:
                _sense()
            if not rig.arm.read_state().moving:
                break

    def _sense() -> None:
        frame = rig.tactile.read()
        contacts[:] += frame.in_contact
        np.maximum(max_depth, frame.depth_m, out=max_depth)

    rig.tactile.reset_reference()
    start = rig.tracker.read()[cfg.object]
    if start.lost:
        raise ConfigError(f"dry run: the tracker cannot see {cfg.object!r}")
    p0 = start.pose2d
    # The object's rearmost point along +x at its centre line, from its footprint at the tracked pose.
    foot = obj.footprint()
    shift = p0.xy - np.array(obj.pose2d.xy)
    back_x = float(np.min(foot[:, 0])) + float(shift[0])
    tip_x = back_x - cfg.standoff_m - allegro.FINGERTIP_RADIUS_M
    wrist_x = tip_x - allegro.PUSH_POSTURE_TIP_FORWARD_M
    z_push = cfg.tip_height_m + allegro.PUSH_POSTURE_TIP_DROP_M
    z_above = cfg.approach_height_m + max(0.0, float(obj.local_bounds()[1][2] - obj.local_bounds()[0][2])) + allegro.PUSH_POSTURE_TIP_DROP_M

    emit("approach", {"object": cfg.object, "start": p0.as_array().tolist()})
    rig.hand.command_positions(allegro.PUSH_POSTURE_RAD)
    rig.arm.command_wrist_pose(Pose3D(np.array([wrist_x, p0.y, z_above]), allegro.FINGERS_DOWN_QUAT))
    wait_until_reached(6.0)
    emit("descend", {})
    rig.arm.command_wrist_pose(Pose3D(np.array([wrist_x, p0.y, z_push]), allegro.FINGERS_DOWN_QUAT))
    wait_until_reached(3.0)
    emit("push", {"distance_m": cfg.push_m})
    x = wrist_x
    x_goal = wrist_x + cfg.standoff_m + cfg.push_m
    while x < x_goal:
        x = min(x_goal, x + cfg.push_speed_m_s * dt)
        rig.arm.command_wrist_pose(Pose3D(np.array([x, p0.y, z_push]), allegro.FINGERS_DOWN_QUAT))
        clock.sleep(dt)
        steps += 1
        _sense()
    push_steps = steps
    emit("retreat", {})
    rig.arm.command_wrist_pose(Pose3D(np.array([x - 0.05, p0.y, z_above]), allegro.FINGERS_DOWN_QUAT))
    wait_until_reached(4.0)
    clock.sleep(0.3)
    end = rig.tracker.read()[cfg.object].pose2d
    snaps: list[str] = []
    if snapshot_dir is not None and rig.cameras:

        snaps = [str(p) for p in save_camera_snapshots(rig, snapshot_dir, prefix=f"dryrun_{cfg.object}")]
    result = DryRunResult(
        object=cfg.object, start_xy_yaw=p0.as_array().round(4).tolist(), end_xy_yaw=end.as_array().round(4).tolist(),
        displacement_m=round(p0.distance_to(end), 4), commanded_push_m=cfg.push_m,
        duration_s=round(clock.now() - t_start, 3), control_steps=steps,
        contact_fraction_per_finger=(contacts / max(1, push_steps)).round(3).tolist(),
        max_depth_mm_per_finger=(max_depth * 1e3).round(3).tolist(), snapshots=snaps,
    )
    emit("done", result.to_dict())
    return result

"""The simulated dry run (``dexmove sim dryrun``): a scripted straight push through the interfaces.

It exercises every role of the rig the way a skill will - tracker, arm, hand, tactile sensing,
cameras, the 30 Hz clock - without any learned model: approach behind the object, descend, push it
``push_m`` away from the robot (+x), retreat. It is a plumbing and physics check of the dry-run
mode, not the DexMove policy (that is the "move object to pose" skill).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from hardware import allegro
from hardware.control import CONTROL_PERIOD_S
from hardware.errors import ConfigError
from hardware.geometry import Pose3D
from hardware.rig import Rig
from hardware.scene.schema import Scene

from .snapshots import save_camera_snapshots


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

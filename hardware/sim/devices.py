"""Simulated implementations of every hardware interface (the dry-run mode).

All devices share one :class:`~hardware.sim.world.SimWorld`; time advances only through
:class:`SimClock` (``rig.clock.sleep(1/30)`` steps the physics), so a control loop written against the
interfaces runs unchanged, and deterministically, in simulation.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from ..arm_reach import ArmReach
from ..errors import DeviceError, check_choice
from ..geometry import Pose3D, axis_angle_to_quat, quat_mul
from ..interfaces import Arm, Clock, DepthCamera, Hand, ObjectTracker, TactileSensor
from ..types import (
    ArmState,
    CameraIntrinsics,
    DepthFrame,
    HandState,
    PixelBox,
    TactileFrame,
    TrackedObject,
    TrackerFrame,
    clip_box,
)
from .camera_noise import CameraNoiseConfig, corrupt_color, corrupt_frame, relative_luminance
from .markerless_model import MarkerlessModel, MarkerlessModelConfig
from .render import SharedRenderer, depth_and_segmentation
from .tactile_model import SimTactileModel, TactileModelConfig
from .tracker_model import TRACKER_MODELS, ArucoModel, ArucoModelConfig, TrackerModel
from .world import SimWorld


class SimClock(Clock):
    """Simulated time: :meth:`sleep` steps the physics."""

    def __init__(self, world: SimWorld):
        self.world = world

    def now(self) -> float:
        return self.world.time

    def sleep(self, duration_s: float) -> None:
        if duration_s < 0:
            raise ValueError(f"cannot sleep a negative duration ({duration_s} s)")
        self.world.advance(duration_s)


class _Stallable:
    """Fault injection for simulated sensors: :meth:`stall` freezes the output for a while, so the
    stale-data watchdog (``Sensor.check_fresh``) trips exactly as it would on a hung USB camera."""

    world: SimWorld
    _stall_until_s = -1.0
    _last_frame = None

    def stall(self, duration_s: float) -> None:
        """Keep returning the last frame (with its old time stamp) for ``duration_s`` of simulated time."""
        self._stall_until_s = self.world.time + float(duration_s)

    def _deliver(self, make):
        if self.world.time < self._stall_until_s and self._last_frame is not None:
            frame = self._last_frame
        else:
            frame = make()
            self._last_frame = frame
        self.check_fresh(frame.stamp_s, self.world.time)
        return frame


class SimArm(Arm):
    """The wrist servo: the floating wrist (a mocap target moved at bounded speed, welded to the hand) or
    the FR3 (the same speed-limited target through IK and joint servos). On the FR3 every target first
    passes the reachability check the real driver runs (:mod:`hardware.arm_reach`): clamped to the nearest
    reachable pose, or refused under ``WorldConfig.arm_reach.mode == "refuse"``."""

    def __init__(self, world: SimWorld, name: str = "sim_arm"):
        super().__init__(name, world.config.workspace, world.config.arm_limits)
        self.world = world
        self.reach: ArmReach | None = None
        if world.arm_servo is not None:
            self.reach = ArmReach(world.arm_servo.ik.config, world.config.arm_reach, world.config.arm_limits,
                                  world.config.workspace)
            self.reach.reset(world.arm_servo.joint_positions())

    def _command(self, pose: Pose3D) -> Pose3D:
        if self.reach is not None:
            # the check starts from the posture the servo is in: its IK ticks resolve the arm's redundancy
            # differently from the check's converged solves, and over a long push the two drift apart
            self.reach.reset(self.world.arm_servo.ik_target())
            pose, chk = self.reach.apply(pose, f"SimArm {self.name!r}")
            if chk.branch_change:  # held only in another posture branch: a joint-space move there
                self.world.move_arm_joints(chk.q_rad, pose)
                return self.world.wrist_target
        self.world.set_wrist_target(pose)
        return self.world.wrist_target

    def reachable(self, pose: Pose3D) -> bool:
        return super().reachable(pose) and (self.reach is None or self.reach.reachable(pose))

    def can_follow(self, path: Sequence[Pose3D]) -> bool:
        return super().can_follow(path) and (self.reach is None or self.reach.can_follow(path))

    def joint_positions(self) -> np.ndarray | None:
        """(7,) the FR3's joint angles (rad); None on the floating wrist."""
        return None if self.world.arm_servo is None else self.world.arm_servo.joint_positions()

    def _halt(self) -> None:
        self.world.hold_wrist()

    def read_state(self) -> ArmState:
        self.require_connected()
        w = self.world
        lin, ang = w.wrist_velocity()
        cmd = w.commanded_wrist_pose()
        tgt = w.wrist_target
        moving = bool(np.linalg.norm(cmd.position - tgt.position) > 1e-5 or cmd.rotation_angle_to(tgt) > 1e-4)
        return ArmState(w.time, w.wrist_pose(), tgt, lin, ang, moving)


class SimHand(Hand):
    """MuJoCo position actuators (PD) on the 16 joints, targets rate-limited to the joint speed limit."""

    def __init__(self, world: SimWorld, name: str = "sim_hand"):
        super().__init__(name, max_speed_rad_s=world.config.max_hand_speed_rad_s)
        self.world = world

    def _command(self, targets_rad: np.ndarray) -> None:
        self.world.set_hand_targets(targets_rad)

    def _halt(self) -> None:
        self.world.hold_hand()

    def read_state(self) -> HandState:
        self.require_connected()
        w = self.world
        return HandState(w.time, w.hand_positions(), w.hand_velocities(), w.hand_targets(), w.hand_efforts(),
                         w.hand_joint_positions())


class SimTactileSensor(_Stallable, TactileSensor):
    """Four simulated fingertip sensors (see :mod:`hardware.sim.tactile_model`)."""

    def __init__(self, world: SimWorld, config: TactileModelConfig | None = None, name: str = "sim_tactile",
                 rng: np.random.Generator | None = None):
        config = config or TactileModelConfig()
        super().__init__(name, config.scales)
        self.world = world
        self.model = SimTactileModel(world, config, rng)

    def read(self) -> TactileFrame:
        self.require_connected()
        return self._deliver(lambda: TactileFrame(self.world.time, self.model.readings()))

    def reset_reference(self) -> None:
        self.require_connected()
        self.model.reset_reference()


@dataclass(frozen=True)
class TrackerNoiseConfig:
    """How the simulated object tracker measures (:data:`~.tracker_model.TrackerModel`: ``exact`` reads the
    simulator state; ``aruco`` and ``markerless`` see the objects from the world's cameras, occlusion
    included, :mod:`.tracker_model`), plus optional white noise and random dropouts on top."""

    position_noise_m: float = 0.0
    yaw_noise_rad: float = 0.0
    dropout_prob: float = 0.0
    """Probability per read that an object's pose is not measured (``lost=True``, last pose kept)."""
    lost_below_z_m: float = -0.05
    """Objects whose origin falls below this height (off the table) are lost."""
    model: TrackerModel = "exact"
    aruco: ArucoModelConfig = field(default_factory=ArucoModelConfig)
    markerless: MarkerlessModelConfig = field(default_factory=MarkerlessModelConfig)

    def __post_init__(self) -> None:
        check_choice(self.model, TRACKER_MODELS, "TrackerNoiseConfig.model")


class SimObjectTracker(_Stallable, ObjectTracker):
    """Object poses from the simulator state, with optional noise and dropouts (seeded)."""

    def __init__(self, world: SimWorld, config: TrackerNoiseConfig | None = None, name: str = "sim_tracker",
                 rng: np.random.Generator | None = None, stale_after_s: float = 0.2):
        super().__init__(name, stale_after_s)
        self.world = world
        self.config = config or TrackerNoiseConfig()
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self._last: dict[str, TrackedObject] = {}
        self._measured_at: tuple[float, bytes] | None = None
        self._model: ArucoModel | MarkerlessModel | None = None
        self._unmarked: tuple[tuple[str, ...], MarkerlessModel] | None = None
        """The objects the ArUco model cannot track at the start, and the markerless model that tracks them."""
        if self.config.model == "aruco":
            self._model = ArucoModel(world, self.config.aruco, self.rng)
            unmarked = self._model.untracked(world.object_poses())
            if unmarked and self.config.aruco.unmarked == "markerless":
                self._unmarked = unmarked, MarkerlessModel(world, self.config.markerless, self.rng)
        elif self.config.model == "markerless":
            self._model = MarkerlessModel(world, self.config.markerless, self.rng)

    @property
    def object_names(self) -> tuple[str, ...]:
        return self.world.object_names

    @property
    def markerless_objects(self) -> tuple[str, ...]:
        """The objects the ArUco model could not track at the start, tracked by the markerless model instead
        (:attr:`~.tracker_model.ArucoModelConfig.unmarked`); empty for the other models."""
        return self._unmarked[0] if self._unmarked is not None else ()

    @property
    def viewpoints_m(self) -> np.ndarray:
        """The world's camera positions (K, 3) for the camera-based models; none for ``exact``."""
        if self._model is None:
            return np.zeros((0, 3))
        return np.array([self.world.camera_frame(c)[1] for c in self.world.camera_names]).reshape(-1, 3)

    def _connect(self) -> None:
        self._last = {}

    def read(self) -> TrackerFrame:
        """The poses at the world's current time: reads at the same time get the same frame (one measurement
        per instant, as a tracker publishing at its camera rate)."""
        self.require_connected()
        state = (self.world.time, self.world.data.qpos.tobytes())  # a pose set by hand is a new instant too
        if self._last_frame is not None and state == self._measured_at and self.world.time >= self._stall_until_s:
            return self._last_frame
        self._measured_at = state
        return self._deliver(self._measure)

    def _measure(self) -> TrackerFrame:
        cfg, now = self.config, self.world.time
        true = self.world.object_poses()
        seen = self._model.measure(true) if self._model is not None else true
        if self._unmarked is not None:
            names, model = self._unmarked
            seen = {**seen, **model.measure({n: true[n] for n in names})}
        out = {}
        for name in self.world.object_names:
            pose = seen[name]
            dropped = cfg.dropout_prob > 0 and self.rng.random() < cfg.dropout_prob
            if pose is None or dropped or true[name].position[2] < cfg.lost_below_z_m:
                prev = self._last.get(name)
                never = pose if pose is not None else Pose3D.identity()  # as the ArUco driver: never seen
                last_pose, last_seen = (prev.pose, prev.last_seen_s) if prev else (never, float("nan"))
                out[name] = TrackedObject(name, last_pose, True, last_seen)
                continue
            if cfg.position_noise_m > 0 or cfg.yaw_noise_rad > 0:
                dp = np.zeros(3)
                dp[:2] = self.rng.normal(0.0, cfg.position_noise_m, 2) if cfg.position_noise_m > 0 else 0.0
                dyaw = float(self.rng.normal(0.0, cfg.yaw_noise_rad)) if cfg.yaw_noise_rad > 0 else 0.0
                pose = Pose3D(pose.position + dp, quat_mul(axis_angle_to_quat([0.0, 0.0, dyaw]), pose.quat))
            out[name] = TrackedObject(name, pose, False, now)
        self._last.update({k: v for k, v in out.items() if not v.lost})
        return TrackerFrame(now, out)


class SimDepthCamera(_Stallable, DepthCamera):
    """Offscreen-rendered RGB-D camera with segmentation (object ids). Cameras given the same
    :class:`~.render.SharedRenderer` (same world and resolution) share one GL context."""

    def __init__(self, world: SimWorld, camera: str, name: str | None = None, stale_after_s: float = 0.2,
                 renderer: SharedRenderer | None = None, noise: CameraNoiseConfig | None = None,
                 rng: np.random.Generator | None = None):
        super().__init__(name or camera, stale_after_s)
        self.world = world
        m = world.model
        self._cam_id = int(m.camera(camera).id)
        self.camera = camera
        self._intrinsics = world.camera_intrinsics(camera)
        self.width, self.height = self._intrinsics.width, self._intrinsics.height
        self._shared = renderer or SharedRenderer(m, self.height, self.width)
        if (self._shared.model, self._shared.height, self._shared.width) != (m, self.height, self.width):
            raise DeviceError(f"camera {self.name!r}: the shared renderer is for another model or resolution "
                              f"({self._shared.width}x{self._shared.height}, camera {self.width}x{self.height})")
        self._renderer: mujoco.Renderer | None = None
        self.labels = {k + 1: n for k, n in enumerate(world.object_names)}
        self.noise = noise or CameraNoiseConfig.ideal()
        """Depth and mask errors (:mod:`.camera_noise`); the default is the renderer's exact output."""
        self.rng = rng if rng is not None else np.random.default_rng([world.seed, 3, self._cam_id])
        """The noise stream (seeded by the world's seed and the camera id unless given)."""
        self.white_balance = 1.0 + np.random.default_rng([world.seed, 4, self._cam_id]).normal(
            0.0, self.noise.white_balance_sigma, 3)
        """This camera's colour channel gains (3,), drawn once (their own stream: the depth noise is unchanged)."""
        self._luminance = np.concatenate(
            [[1.0], [relative_luminance(world.scene.object(n).rgba()) for n in world.object_names]])
        """Each segmentation id's colour luminance (K + 1,), for the dark-surface holes."""

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return self._intrinsics

    @property
    def camera_pose(self) -> Pose3D:
        return self.world.camera_pose(self.camera)

    @property
    def has_segmentation(self) -> bool:
        return True

    def _connect(self) -> None:
        self._renderer = self._shared.acquire(self.name)

    def _close(self) -> None:
        if self._renderer is not None:
            self._renderer = None
            self._shared.release()

    def capture(self) -> DepthFrame:
        self.require_connected()
        return self._deliver(self._render)

    def capture_geometry(self, roi: PixelBox | None = None) -> DepthFrame:
        """Depth and segmentation only (one render pass instead of two; with ``roi`` only that box read
        back, the rest invalid); ``color`` is all zero."""
        self.require_connected()
        return self._deliver(lambda: self._render(color=False, roi=roi))

    def capture_color(self) -> np.ndarray:
        """Colour only (one render pass instead of two); a stalled camera stalls here too."""
        self.require_connected()
        if self.world.time < self._stall_until_s and self._last_frame is not None:
            return self._deliver(self._render).color  # the old frame, or StaleSensorError
        self._renderer.update_scene(self.world.data, self._cam_id)
        return corrupt_color(self._renderer.render().copy(), self.white_balance, self.noise, self.rng)

    def _render(self, color: bool = True, roi: PixelBox | None = None) -> DepthFrame:
        r, d = self._renderer, self.world.data
        if roi is not None:
            roi = clip_box(roi, self.width, self.height)
        if color:
            r.update_scene(d, self._cam_id)
            rgb = corrupt_color(r.render().copy(), self.white_balance, self.noise, self.rng)
        else:
            rgb = np.zeros((self.height, self.width, 3), np.uint8)
        r.update_scene(d, self._cam_id)
        depth, raw = depth_and_segmentation(r, self.world.model, roi)  # one pass gives both
        far = float(self.world.model.vis.map.zfar * self.world.model.stat.extent)
        depth[(depth <= 0) | (depth >= 0.999 * far)] = 0.0
        ids, types = raw[..., 0], raw[..., 1]
        seg = np.zeros(ids.shape, dtype=np.int32)
        is_geom = (types == int(mujoco.mjtObj.mjOBJ_GEOM)) & (ids >= 0)
        seg[is_geom] = self.world.geom_object_index[ids[is_geom]]
        depth, seg = corrupt_frame(depth, seg, self._intrinsics, self.noise, self.rng, self._luminance)
        if roi is not None:  # the box in a full-size frame, the rest invalid
            u0, v0, u1, v1 = roi
            full_d = np.zeros((self.height, self.width), np.float32)
            full_s = np.zeros((self.height, self.width), np.int32)
            full_d[v0:v1, u0:u1], full_s[v0:v1, u0:u1] = depth, seg
            depth, seg = full_d, full_s
        return DepthFrame(self.world.time, rgb, depth, self._intrinsics, self.camera_pose, seg, dict(self.labels))


@dataclass(frozen=True)
class SimSensorsConfig:
    """Noise and seeds of the simulated sensors."""

    tactile: TactileModelConfig = field(default_factory=TactileModelConfig)
    tracker: TrackerNoiseConfig = field(default_factory=TrackerNoiseConfig)
    camera: CameraNoiseConfig = field(default_factory=CameraNoiseConfig)
    """The depth cameras' errors: RealSense-like by default, ``CameraNoiseConfig.ideal()`` for exact ones."""

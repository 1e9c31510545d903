import numpy as np

from hardware import allegro
from hardware.geometry import Pose3D
from hardware.scene import load_scene_text
from hardware.sim import SimWorld, WorldConfig

from .conftest import FINGERS_DOWN, place_above, straight_fingers_world

SLIDE_SCENE = """
name: slide
table:
  size: [1.2, 0.6]
  friction: 0.3
  patches: {patches}
objects:
  - {{name: puck, shape: box, size: [0.06, 0.06, 0.03], mass: 0.2, friction: 0.3, pose: [-0.45, 0.0, 0]}}
"""


def test_hand_pushing_object_moves_it(small_scene):
    world = straight_fingers_world(small_scene)
    book0 = world.object_pose("book").position.copy()
    # middle fingertip 2 cm behind the book's -x face, cap 1.5 cm above the table
    z = place_above(world, book0[0] - 0.105 - 0.025, book0[1], clearance_m=0.003)
    start = world.wrist_pose().position.copy()
    world.set_wrist_target(Pose3D(start + [0.15, 0.0, 0.0], FINGERS_DOWN))
    world.advance(1.5)
    book1 = world.object_pose("book").position
    assert book1[0] - book0[0] > 0.08, (book0, book1)
    assert abs(book1[2] - book0[2]) < 0.005  # still on the table
    assert abs(z - world.wrist_pose().position[2]) < 0.01
    assert not world.has_nan()


def _slide_distance(patches: str) -> float:
    world = SimWorld(load_scene_text(SLIDE_SCENE.format(patches=patches), source="slide.yaml"))
    world.teleport_wrist(Pose3D(np.array([-0.2, 0.0, 0.5]), FINGERS_DOWN))
    x0 = world.object_pose("puck").position[0]
    world.set_object_velocity("puck", [1.2, 0.0, 0.0])
    world.advance(1.5)
    assert np.linalg.norm(world.object_velocity("puck")[:3]) < 1e-3  # came to rest
    return float(world.object_pose("puck").position[0] - x0)


def test_high_friction_patch_shortens_slide():
    bare = _slide_distance("[]")
    taped = _slide_distance("[{name: tape, center: [-0.25, 0.0], size: [0.3, 0.6], friction: 1.2}]")
    assert bare > 0.15
    assert taped < 0.6 * bare, (bare, taped)


def _random_motion(world: SimWorld, seed: int, seconds: float, center: np.ndarray | None = None) -> np.ndarray:
    rng = np.random.default_rng(seed)
    center = world.wrist_pose().position.copy() if center is None else center
    states = []
    for k in range(int(seconds * world.config.control_hz)):
        if k % 3 == 0:
            q = rng.uniform(allegro.JOINT_LOWER_RAD, allegro.JOINT_UPPER_RAD)
            world.set_hand_targets(q)
            world.set_wrist_target(Pose3D(center + rng.uniform(-0.05, 0.05, 3), FINGERS_DOWN))
        world.step_control()
        assert not world.has_nan(), f"NaN at t={world.time:.2f}s"
        states.append(world.data.qpos.copy())
    return np.array(states)


def test_same_seed_same_trajectory(small_scene):
    a = _random_motion(SimWorld(small_scene, seed=7), 7, 1.0)
    b = _random_motion(SimWorld(small_scene, seed=7), 7, 1.0)
    assert np.array_equal(a, b)
    c = _random_motion(SimWorld(small_scene, seed=7), 8, 1.0)
    assert not np.array_equal(a, c)


def test_no_nan_in_10s_of_random_hand_motion(small_scene):
    world = SimWorld(small_scene)
    states = _random_motion(world, 0, 10.0)
    assert np.all(np.isfinite(states))
    q = world.hand_positions()
    assert np.all(q >= allegro.JOINT_LOWER_RAD - 0.05) and np.all(q <= allegro.JOINT_UPPER_RAD + 0.05)


def test_wrist_respects_speed_limit(small_scene):
    world = SimWorld(small_scene)
    start = world.commanded_wrist_pose().position.copy()
    world.set_wrist_target(Pose3D(start + [0.3, 0.0, 0.0], world.wrist_target.quat))
    world.advance(0.4)
    moved = np.linalg.norm(world.commanded_wrist_pose().position - start)
    vmax = world.config.arm_limits.max_linear_speed_m_s
    assert moved <= vmax * 0.4 + 1e-6
    assert moved > 0.9 * vmax * 0.4


def test_physics_timestep_and_control_rate(small_scene):
    cfg = WorldConfig()
    assert cfg.timestep_s <= 0.002
    world = SimWorld(small_scene, cfg)
    world.step_control()
    assert abs(world.time - 1.0 / 30.0) < 1e-9


def test_scene_rest_poses_are_stable(small_scene):
    world = SimWorld(small_scene)
    before = {n: p.position.copy() for n, p in world.object_poses().items()}
    world.advance(1.0)
    for n, p in world.object_poses().items():
        assert np.linalg.norm(p.position - before[n]) < 1e-3, n
    pen, _ = world.max_penetration()
    assert pen < 1e-3


def test_state_save_and_restore_reproduces_the_trajectory(small_scene):
    world = SimWorld(small_scene)
    _random_motion(world, 1, 0.5)
    saved = world.get_state()
    center = world.config.home_wrist_pose.position
    a = _random_motion(world, 2, 0.5, center)
    world.set_state(saved)
    b = _random_motion(world, 2, 0.5, center)
    assert np.array_equal(a, b)

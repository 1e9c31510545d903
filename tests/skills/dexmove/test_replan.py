"""The model-based push planner (skills.dexmove.replan), the slip detector and the push-segment recorder hook."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hardware.control import CONTROL_PERIOD_S
from skills import MoveGoal, get_skill
from skills.dexmove import MoveConfig
from skills.dexmove.checks import slipping
from skills.dexmove.replan import ReplanConfig, ReplanPolicy

from .test_skill import BehindContact, HoldForce


@pytest.fixture(scope="module")
def planner():
    return ReplanPolicy()


def test_object_motion_is_speed_limited_monotone_and_converges(planner):
    cfg = planner.config
    far = planner.object_motion(np.zeros(3), np.array([0.3, 0.0, 0.0]))
    assert far.shape == (cfg.horizon, 3)
    steps = np.diff(np.vstack([np.zeros(3), far]), axis=0)
    np.testing.assert_allclose(np.linalg.norm(steps[:, :2], axis=1), cfg.speed_m_s * CONTROL_PERIOD_S, rtol=1e-9)
    assert np.all(far[:, 2] == 0.0)
    turn = planner.object_motion(np.zeros(3), np.array([0.0, 0.0, math.pi / 2]))
    assert np.all(np.diff(turn[:, 2]) > 0) and turn[0, 2] <= cfg.yaw_gain * cfg.yaw_rate_rad_s * CONTROL_PERIOD_S + 1e-12
    # the turn leads the translation: a larger fraction of the remaining yaw than of the remaining distance
    both = planner.object_motion(np.zeros(3), np.array([0.3, 0.0, 0.5]))
    assert both[0, 2] / 0.5 > both[0, 0] / 0.3
    near = planner.object_motion(np.zeros(3), np.array([0.002, 0.0, 0.0]))
    # inside tau_min the remaining error shrinks by a fixed fraction per frame, never overshooting
    assert 0.0 < near[-1, 0] < 0.002
    np.testing.assert_allclose(near[0, 0], 0.002 * CONTROL_PERIOD_S / cfg.tau_min_s)
    assert np.all(planner.object_motion(np.array([0.1, 0.2, 1.0]), np.array([0.1, 0.2, 1.0])) == 0.0)


def test_yaw_goes_the_short_way_round(planner):
    m = planner.object_motion(np.array([0.0, 0.0, 3.0]), np.array([0.0, 0.0, -3.0]))
    assert m[-1, 2] > 0  # +0.28 rad across pi, not -6 rad


def test_the_replanned_push_moves_the_book_to_its_target(sim):
    world, rig = sim
    x0, y0 = world.object_pose("book").position[:2]
    segments = Recorder()
    sk = get_skill("move_object_to_pose", contact=BehindContact(0.1), force=HoldForce(),
                   policy=ReplanPolicy(ReplanConfig(speed_m_s=0.1)), max_time_s=8.0, recorder=segments)
    res = sk.run(rig, MoveGoal(object="book", x=float(x0) + 0.1, y=float(y0), yaw=0.0))
    moved = world.object_pose("book").position[0] - x0
    assert moved > 0.07, f"book moved only {moved:.3f} m ({res.message})"
    assert res.metrics["chunks"] >= 3
    # the recorder saw each push segment: its contact, every push step, and how it ended
    assert segments.contacts == len(segments.outcomes) >= 1
    assert segments.steps == res.metrics["steps"]
    assert segments.outcomes[-1] in ("success", "lost_contact", "slipped", "stalled", "timeout")
    assert segments.contact_hand.shape == (25,) and segments.cloud.shape[1] == 3


class Recorder:
    def __init__(self):
        self.contacts, self.steps, self.outcomes = 0, 0, []
        self.contact_hand = self.cloud = None

    def contact(self, cloud_m, contact_hand):
        self.contacts += 1
        self.cloud, self.contact_hand = np.asarray(cloud_m), np.asarray(contact_hand)

    def step(self, obs):
        assert np.all(np.isfinite(obs.obj_pose))
        self.steps += 1

    def end(self, outcome):
        self.outcomes.append(outcome)


def _window(wrist_dx: float, obj_dx: float, obj_dyaw: float = 0.0, n: int = 30) -> np.ndarray:
    s = np.linspace(0.0, 1.0, n)[:, None]
    return np.hstack([s * [wrist_dx, 0.0], s * [obj_dx, 0.0, obj_dyaw]])


def test_slip_is_the_wrist_travelling_while_the_object_stays():
    cfg = MoveConfig()
    assert slipping(_window(0.06, 0.0), cfg)                 # fingers slide along the object
    assert not slipping(_window(0.06, 0.05), cfg)            # the object follows
    assert not slipping(_window(0.06, 0.0, obj_dyaw=0.4), cfg)  # the object turns instead
    assert not slipping(_window(0.02, 0.0), cfg)             # too little travel to tell

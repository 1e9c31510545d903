"""The DexMove skill's closed loop, exercised with simple scripted planners (the learned ones are tested
with the shipped checkpoints in test_move_object_to_pose_nets.py)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from hardware.allegro import PUSH_POSTURE_RAD, PUSH_POSTURE_TIP_DROP_M, PUSH_POSTURE_TIP_FORWARD_M
from hardware.errors import ConfigError
from hardware.geometry import mat_to_rot6d, quat_to_mat
from hardware.sim import SimRigSettings, build_sim_rig
from skills import MoveGoal, get_skill
from skills.dexmove.planners import HandPlan

DOWN_QUAT = np.array([0.0, 1.0, 0.0, 0.0])


class BehindContact:
    """Fingertips 2 cm behind the object's rear face (-x side), fingers down, palm facing +x."""

    def __init__(self, half_depth_m: float):
        self.half_depth_m = half_depth_m

    def propose(self, cloud_m, obj_pose, target, k, seed):
        x = float(np.min(cloud_m[:, 0])) - 0.02 - 0.012 - PUSH_POSTURE_TIP_FORWARD_M
        pos = np.array([x, float(obj_pose[1]), 0.015 + PUSH_POSTURE_TIP_DROP_M])
        row = np.concatenate([PUSH_POSTURE_RAD, mat_to_rot6d(quat_to_mat(DOWN_QUAT)), pos])
        return np.repeat(row[None], k, axis=0)


class HoldForce:
    def reset(self):
        pass

    def plan(self, history, target):
        return np.repeat(history["force"][-1:], 5, axis=0)


class PushAlongX:
    """Advance the wrist along +x at 8 cm/s until the object reaches the target's x."""

    def __init__(self, stop_after: int | None = None):
        self.calls = 0
        self.stop_after = stop_after

    def predict(self, history, target, forces, seed):
        self.calls += 1
        pos = history["wrist_pos"][-1].astype(float)
        left = float(target[0] - history["obj_pose"][-1][0])
        step = 0.08 / 30 if left > 0.004 and (self.stop_after is None or self.calls <= self.stop_after) else 0.0
        wrist = np.stack([pos + np.array([step * (i + 1), 0.0, 0.0]) for i in range(5)])
        return HandPlan(np.repeat(PUSH_POSTURE_RAD[None], 5, 0), wrist,
                        np.repeat(history["wrist_rot6d"][-1:].astype(float), 5, 0))


def skill(**kw):
    return get_skill("move_object_to_pose", contact=BehindContact(0.1), force=HoldForce(),
                     policy=kw.pop("policy", PushAlongX()), max_time_s=kw.pop("max_time_s", 6.0), **kw)


def test_closed_loop_pushes_the_book_to_its_target(sim):
    world, rig = sim
    x0, y0 = world.object_pose("book").position[:2]
    events = []
    res = skill().run(rig, MoveGoal(object="book", x=float(x0) + 0.08, y=float(y0), yaw=0.0), events.append)
    phases = [e.data["phase"] for e in events if e.kind == "phase"]
    assert phases[:3] == ["perceive", "perceive", "contact"] and "push" in phases and phases[-1] == "verify"
    moved = world.object_pose("book").position[0] - x0
    assert moved > 0.05, f"book moved only {moved:.3f} m"
    assert res.metrics["chunks"] >= 2
    assert res.metrics["time_s"] > 0
    assert any(e.kind == "step" and e.data.get("in_contact") and any(e.data["in_contact"]) for e in events)


def test_push_steps_report_the_field_the_planned_forces_and_each_chunk(sim):
    world, rig = sim
    x0, y0 = world.object_pose("book").position[:2]
    events = []
    res = skill().run(rig, MoveGoal(object="book", x=float(x0) + 0.08, y=float(y0), yaw=0.0), events.append)
    push = [e.data for e in events if e.kind == "step" and e.data.get("phase") == "push"]
    assert push and all(np.shape(d["tactile"]) == (4, 33, 4) and len(d["planned_force_mm"]) == 4 for d in push)
    chunks = [d["chunk"] for d in push if "chunk" in d]
    assert len(chunks) == res.metrics["chunks"]  # one report per planned chunk, on its first step
    assert all(np.shape(c["wrist_pos"]) == (5, 3) and np.shape(c["force_mm"]) == (5, 4) for c in chunks)
    # HoldForce plans the last measured G: the first step of a chunk reports it, in mm
    first = next(d for d in push if "chunk" in d)
    assert np.allclose(first["planned_force_mm"], first["chunk"]["force_mm"][0], atol=1e-3)
    clouds = [e.data for e in events if e.kind == "info" and e.data.get("cloud") is not None]
    assert clouds and clouds[0]["object"] == "book" and np.shape(clouds[0]["cloud"])[1] == 3


def test_a_stalled_push_recovers_then_reports_failure(sim):
    world, rig = sim
    x0, y0 = world.object_pose("book").position[:2]
    res = skill(policy=PushAlongX(stop_after=2), max_time_s=8.0, max_recoveries=1).run(
        rig, MoveGoal(object="book", x=float(x0) + 0.15, y=float(y0), yaw=0.0))
    assert not res.success and res.status == "failed"
    assert res.metrics["retries"] == 1
    assert res.metrics["reason"] in ("stalled", "lost_contact", "timeout")


def test_bad_goals_never_move_the_robot(sim):
    world, rig = sim
    wrist = world.wrist_pose().position.copy()
    for goal in ({"object": "nope", "x": 0.0, "y": 0.0}, {"object": "book", "x": 0.0, "y": 9.0},
                 {"object": "book", "x": math.inf, "y": 0.0}):
        with pytest.raises(ConfigError):
            skill().run(rig, goal)
    np.testing.assert_array_equal(world.wrist_pose().position, wrist)


def test_stale_tracker_stops_the_skill(sim):
    world, rig = sim
    x0, y0 = world.object_pose("book").position[:2]
    policy = PushAlongX()
    stalled = {"done": False}

    def on_event(e):
        if e.kind == "phase" and e.data["phase"] == "push" and not stalled["done"]:
            rig.tracker.stall(2.0)
            stalled["done"] = True

    res = skill(policy=policy).run(rig, MoveGoal(object="book", x=float(x0) + 0.1, y=float(y0)), on_event)
    assert res.status == "failed" and "StaleSensorError" in res.message
    assert rig.arm.stopped and rig.hand.stopped
    rig.clear_stop()


def test_nan_tactile_stops_the_skill(sim, monkeypatch):
    world, rig = sim
    x0, y0 = world.object_pose("book").position[:2]
    real_read = rig.tactile.read
    count = {"n": 0}

    def bad_read():
        frame = real_read()
        count["n"] += 1
        if count["n"] > 40:
            frame.fingers[0].field[0, 0] = np.nan
        return frame

    monkeypatch.setattr(rig.tactile, "read", bad_read)
    res = skill().run(rig, MoveGoal(object="book", x=float(x0) + 0.1, y=float(y0)))
    assert res.status == "failed" and "NaN" in res.message
    assert rig.arm.stopped
    rig.clear_stop()


def test_plan_increments_are_applied_to_the_current_command():
    from hardware.geometry import rot6d_to_mat
    from skills.dexmove.networks import _onto_command

    r6 = mat_to_rot6d(quat_to_mat(DOWN_QUAT))
    hist = {"a_hand": np.zeros((5, 16)), "a_hand_plan": np.full((5, 16), 0.1),
            "wrist_pos": np.zeros((5, 3)), "wrist_pos_plan": np.tile([0.0, 0.0, -0.003], (5, 1)),
            "wrist_rot6d": np.tile(r6, (5, 1)), "wrist_rot6d_plan": np.tile(r6, (5, 1))}
    pred_pos = np.array([[0.01 * (k + 1), 0.0, 0.0] for k in range(5)])
    a, p, r = _onto_command(hist, np.full((5, 16), 0.02), pred_pos, np.tile(r6, (5, 1)))
    np.testing.assert_allclose(a, 0.12)
    np.testing.assert_allclose(p, pred_pos + [0.0, 0.0, -0.003])
    np.testing.assert_allclose(rot6d_to_mat(r[0]), quat_to_mat(DOWN_QUAT), atol=1e-9)


def _drop_book_reads(rig, monkeypatch, first: int, last: int):
    """Mark the book's pose estimate lost (last pose kept) for tracker reads first..last."""
    from dataclasses import replace as dc_replace

    real_read = rig.tracker.read
    count = {"n": 0}

    def read():
        frame = real_read()
        count["n"] += 1
        if first <= count["n"] <= last:
            frame.objects["book"] = dc_replace(frame.objects["book"], lost=True)
        return frame

    monkeypatch.setattr(rig.tracker, "read", read)


def test_a_brief_pose_dropout_is_ridden_through(sim, monkeypatch):
    world, rig = sim
    x0, y0 = world.object_pose("book").position[:2]
    _drop_book_reads(rig, monkeypatch, 1, 6)  # lost at the very first read, and a few more
    res = skill().run(rig, MoveGoal(object="book", x=float(x0) + 0.08, y=float(y0), yaw=0.0))
    assert res.metrics["reason"] != "object_lost"
    assert world.object_pose("book").position[0] - x0 > 0.05


def test_a_long_pose_dropout_stops_the_push(sim, monkeypatch):
    world, rig = sim
    x0, y0 = world.object_pose("book").position[:2]
    _drop_book_reads(rig, monkeypatch, 30, 10**6)  # lost for good once the push is under way
    res = skill(max_recoveries=0).run(rig, MoveGoal(object="book", x=float(x0) + 0.15, y=float(y0), yaw=0.0))
    assert not res.success and res.metrics["reason"] == "object_lost"


def test_a_release_outside_tolerance_is_corrected_by_a_new_push(sim, monkeypatch):
    world, rig = sim
    x0, y0 = world.object_pose("book").position[:2]
    contact = BehindContact(0.1)
    calls = {"propose": 0, "verify": 0}
    propose = contact.propose

    def counting_propose(*a, **kw):
        calls["propose"] += 1
        return propose(*a, **kw)

    contact.propose = counting_propose
    sk = get_skill("move_object_to_pose", contact=contact, force=HoldForce(), policy=PushAlongX(), max_time_s=10.0)
    verify = sk._verify

    def disturbed_verify(*a, **kw):  # the first release knocks the object 4 cm back (as a sticky finger would)
        calls["verify"] += 1
        pose = verify(*a, **kw)
        return type(pose)(pose.x - 0.04, pose.y, pose.yaw) if calls["verify"] == 1 else pose

    monkeypatch.setattr(sk, "_verify", disturbed_verify)
    events = []
    res = sk.run(rig, MoveGoal(object="book", x=float(x0) + 0.08, y=float(y0), yaw=0.0), events.append)
    assert res.success, res.message
    assert res.metrics["corrections"] == 1 and calls["propose"] == 2 and calls["verify"] == 2
    assert any(e.kind == "warning" and "correcting (1/2)" in e.data["message"] for e in events)

    world.reset()
    calls.update(propose=0, verify=0)
    sk.config = dataclasses.replace(sk.config, max_corrections=0)
    res = sk.run(rig, MoveGoal(object="book", x=float(x0) + 0.08, y=float(y0), yaw=0.0))
    assert not res.success and res.metrics["reason"] == "outside tolerance after release"
    assert res.metrics["corrections"] == 0 and calls["propose"] == 1


class RunAway(PushAlongX):
    """Asks for wrist positions past the workspace's x limit after a few chunks."""

    def predict(self, history, target, forces, seed):
        plan = super().predict(history, target, forces, seed)
        if self.calls > 3:
            plan.wrist_pos[:, 0] = 0.9
        return plan


def test_a_prediction_past_the_workspace_is_held_inside_it(sim):
    world, rig = sim
    x0, y0 = world.object_pose("book").position[:2]
    res = skill(policy=RunAway(), max_recoveries=0, max_time_s=3.0).run(
        rig, MoveGoal(object="book", x=float(x0) + 0.1, y=float(y0), yaw=0.0))
    assert "SafetyError" not in res.message and "outside the workspace" not in res.message
    hi = rig.arm.workspace.upper_m[0]
    assert rig.arm.read_state().target_pose.position[0] <= hi - 1e-3 + 1e-9


def test_options_timeout_alias_and_unknown_names():
    sk = get_skill("move_object_to_pose", contact=object(), force=object(), policy=object(), timeout_s=7.5)
    assert sk.config.max_time_s == 7.5
    with pytest.raises(ConfigError, match="max_tmie_s.*known"):
        get_skill("move_object_to_pose", contact=object(), force=object(), policy=object(), max_tmie_s=3.0)


class OnTopContact:
    """The contact pose puts the fingertips 2 cm *into* the book from above (fingers down over its
    middle): a bad candidate that brings the hand down on the object."""

    def propose(self, cloud_m, obj_pose, target, k, seed):
        top = float(np.max(cloud_m[:, 2]))
        pos = np.array([float(obj_pose[0]) - PUSH_POSTURE_TIP_FORWARD_M, float(obj_pose[1]), top - 0.02 + PUSH_POSTURE_TIP_DROP_M])
        row = np.concatenate([PUSH_POSTURE_RAD, mat_to_rot6d(quat_to_mat(DOWN_QUAT)), pos])
        return np.repeat(row[None], k, axis=0)


def _descend_on_top(descent_block_rad):
    world, rig = build_sim_rig(SimRigSettings(perception="model"))
    with rig:
        x0, y0 = world.object_pose("book").position[:2]
        events, lowest = [], []

        def watch(e):
            events.append(e)
            if e.kind == "step" and e.data.get("phase") == "contact" and "wrist_pos" in e.data:
                lowest.append(e.data["wrist_pos"][2])

        # max_*_penetration_m=inf: the candidate is not screened out as colliding with the object
        sk = get_skill("move_object_to_pose", contact=OnTopContact(), force=HoldForce(),
                       policy=PushAlongX(stop_after=0), max_time_s=1.0, max_recoveries=0,
                       max_link_penetration_m=math.inf, max_tip_penetration_m=math.inf,
                       descent_block_rad=descent_block_rad)
        sk.run(rig, MoveGoal(object="book", x=float(x0) + 0.05, y=float(y0), yaw=0.0), watch)
    stops = [e for e in events if e.kind == "info" and "the descent stops there" in e.data.get("message", "")]
    return min(lowest), stops


def test_a_descent_whose_fingers_meet_the_object_stops_there():
    low, stops = _descend_on_top(0.3)
    assert len(stops) == 1
    low_off, none = _descend_on_top(math.inf)  # the guard off: the hand goes on down on the book
    assert not none
    assert low > low_off + 0.002  # the wrist stopped where the fingers met the book


class _Recorder:
    def __init__(self):
        self.steps = []

    def contact(self, cloud_m, contact_hand):
        pass

    def step(self, obs):
        self.steps.append(obs)

    def end(self, outcome):
        pass


class CloseFingersPush(PushAlongX):
    """PushAlongX with the index and middle fingers abducted towards each other (4.9 mm apart, inside the
    self-collision filter's 6 mm margin)."""

    POSTURE = PUSH_POSTURE_RAD.copy()
    POSTURE[0], POSTURE[4] = -0.3, 0.3

    def predict(self, history, target, forces, seed):
        plan = super().predict(history, target, forces, seed)
        return dataclasses.replace(plan, a_hand=np.repeat(self.POSTURE[None], 5, 0))


def test_recorded_commands_are_the_planners_not_the_safety_layers(sim):
    """Rollout labels (``a_hand_cmd`` -> the dataset's ``a_hand_plan``) are what the planner commanded;
    the self-collision filter's change is applied at execution, for the learned policy as for the expert."""
    from dexmove.hand_model import self_collision_guard

    world, rig = sim
    filtered = self_collision_guard().filter(CloseFingersPush.POSTURE, 0.006)
    assert np.abs(filtered - CloseFingersPush.POSTURE).max() > 0.01  # the filter does change this posture
    sk = skill(policy=CloseFingersPush(stop_after=20), max_time_s=2.0)
    rec = _Recorder()
    sk.recorder = rec
    x0, y0 = world.object_pose("book").position[:2]
    sk.run(rig, MoveGoal(object="book", x=float(x0) + 0.08, y=float(y0), yaw=0.0))
    assert len(rec.steps) > 10
    for obs in rec.steps[1:]:
        np.testing.assert_allclose(obs.a_hand_cmd, CloseFingersPush.POSTURE, atol=1e-6)
    executed = rig.hand.read_state().targets_rad
    assert np.abs(executed - CloseFingersPush.POSTURE).max() > 0.01  # what the hand was told differs


def test_the_target_shown_near_the_goal_has_a_residual_floor():
    from hardware.geometry import Pose2D
    from skills.dexmove import MoveConfig, shown_target
    from skills.move_goal import Tolerance

    cfg = MoveConfig(min_shown_residual_m=0.04, min_shown_turn_rad=0.1)
    tol = Tolerance(0.01, math.radians(3.0))
    pose = np.array([0.10, 0.20, 0.5])
    # 2 cm and 4 deg to go, both outside 0.7 of the tolerance: stretched along the residual to 4 cm / 0.1 rad
    shown = shown_target(pose, Pose2D(0.10 + 0.012, 0.20 - 0.016, 0.5 - math.radians(4.0)), False, tol, cfg)
    assert shown.dtype == np.float32
    np.testing.assert_allclose(shown, [0.10 + 0.024, 0.20 - 0.032, 0.4], atol=1e-6)
    # inside the success margin (5 mm, 1 deg): the true target, so a finished component is not pushed on
    near = Pose2D(0.105, 0.20, 0.5 + math.radians(1.0))
    np.testing.assert_allclose(shown_target(pose, near, False, tol, cfg), [near.x, near.y, near.yaw], atol=1e-6)
    # beyond the floor: the true target; the yaw look-ahead still clips
    far = Pose2D(0.30, 0.20, 0.5 + 1.0)
    np.testing.assert_allclose(shown_target(pose, far, False, tol, cfg, yaw_lookahead_rad=0.6), [0.30, 0.20, 1.1],
                               atol=1e-6)
    # a free yaw is shown as the current one; with the floors at 0 the true target is shown
    assert shown_target(pose, far, True, tol, cfg)[2] == pytest.approx(0.5)
    off = MoveConfig(min_shown_residual_m=0.0, min_shown_turn_rad=0.0)
    np.testing.assert_allclose(shown_target(pose, near, False, Tolerance(0.001, 0.001), off),
                               [near.x, near.y, near.yaw], atol=1e-6)


class HoldStill(PushAlongX):
    """Records the targets it is shown and keeps the wrist where it is."""

    def __init__(self):
        super().__init__(stop_after=0)
        self.targets = []

    def predict(self, history, target, forces, seed):
        self.targets.append((np.asarray(target, float).copy(), history["obj_pose"][-1].astype(float).copy()))
        return super().predict(history, target, forces, seed)


@pytest.mark.parametrize("recording", [False, True])
def test_the_networks_see_the_floored_target_unless_recording(sim, recording):
    world, rig = sim
    pose = world.object_pose("book").to_pose2d()
    policy = HoldStill()
    sk = skill(policy=policy, max_time_s=1.0, max_recoveries=0, min_shown_residual_m=0.045)
    if recording:
        sk.recorder = _Recorder()
    sk.run(rig, MoveGoal(object="book", x=pose.x + 0.02, y=pose.y, yaw=pose.yaw))  # 2 cm: tolerance 1 cm
    assert policy.targets
    shown, obj = policy.targets[0]
    want = 0.02 if recording else 0.045  # recorded segments are labelled with the goal's own target
    assert math.hypot(shown[0] - obj[0], shown[1] - obj[1]) == pytest.approx(want, abs=0.004)


def test_the_guard_ends_a_push_before_the_next_command_reaches_another_object():
    """``near_neighbour`` when the commanded hand comes within 3 mm of another object's points, or within
    2.5 cm of the part of it where a touch could tip it over; nothing otherwise."""
    from types import SimpleNamespace

    from dexmove.hand_model import kinematic_hand
    from skills.dexmove.config import MoveConfig
    from skills.dexmove.hand_safety import HandSafety
    from skills.dexmove.push import PushLoop
    from skills.perception_source import Neighbours

    loop = PushLoop(MoveConfig(), force=None, policy=None, safety=HandSafety(0.0, 0.0))
    wrist = np.array([0.0, 0.0, 0.30])
    plan = HandPlan(np.repeat(PUSH_POSTURE_RAD[None], 5, 0), np.repeat(wrist[None], 5, 0),
                    np.repeat(mat_to_rot6d(quat_to_mat(DOWN_QUAT))[None], 5, 0))
    tip = kinematic_hand().tips(np.concatenate([wrist, DOWN_QUAT, PUSH_POSTURE_RAD]))[0]
    out = tip + np.array([0.0, -1.0, 0.0]) * 0.05  # 5 cm beside the index fingertip, outwards

    def state(offset_m: float, fragile: bool):
        point = tip + (out - tip) / np.linalg.norm(out - tip) * offset_m
        return SimpleNamespace(plan=plan, k=0, abduction=np.zeros(16), ws_lo=np.full(3, -1.0), ws_hi=np.full(3, 1.0),
                               neighbours=Neighbours(point[None].astype(np.float32), np.array([fragile])))

    def _guard(push_loop, st):
        return push_loop.guard(st, push_loop.next_command(st))

    r = 0.012  # about the fingertip's radius: the points lie beyond its surface by offset - r
    assert _guard(loop, state(r + 0.001, False)) == "near_neighbour"
    assert _guard(loop, state(r + 0.01, False)) is None
    assert _guard(loop, state(r + 0.01, True)) == "near_neighbour"  # a can's top: kept 2.5 cm away
    assert _guard(loop, state(r + 0.04, True)) is None
    off = PushLoop(MoveConfig(push_neighbour_clearance_m=None), force=None, policy=None, safety=HandSafety(0.0, 0.0))
    assert _guard(off, state(r + 0.001, False)) is None


def test_a_push_that_carries_the_object_over_the_table_edge_ends():
    from types import SimpleNamespace

    from hardware.geometry import Pose2D
    from skills.dexmove.checks import CHECKS, check_table_edge
    from skills.dexmove.config import MoveConfig

    assert check_table_edge in CHECKS
    square = np.array([[-0.05, -0.05], [0.05, -0.05], [0.05, 0.05], [-0.05, 0.05]])
    s = SimpleNamespace(footprint_local=square, table_half_m=np.array([0.5, 0.4]))
    at = lambda x, y: SimpleNamespace(obj_pose2d=Pose2D(x, y, 0.0))  # noqa: E731
    cfg = MoveConfig()
    assert check_table_edge(s, at(0.0, 0.375), cfg, 0.0) is None  # its edge 2.5 cm past the table's: not yet
    assert check_table_edge(s, at(0.0, 0.385), cfg, 0.0) == "leaving_table"
    assert check_table_edge(s, at(-0.49, 0.0), cfg, 0.0) == "leaving_table"
    assert check_table_edge(SimpleNamespace(footprint_local=None, table_half_m=None), at(0.0, 0.5), cfg, 0.0) is None


def test_an_object_the_tracker_never_sees_fails_the_run_without_stopping_the_robot():
    world, rig = build_sim_rig(SimRigSettings(perception="model", tracker_dropout_prob=1.0))
    with rig:
        res = skill().run(rig, MoveGoal(object="book", x=0.0, y=-0.2, yaw=0.0))
        assert not res.success and res.metrics["reason"] == "object_lost"
        assert "cannot see 'book', not even with the hand lifted and moved aside" in res.message
        assert not rig.arm.stopped and not rig.hand.stopped

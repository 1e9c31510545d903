"""`dexmove record rollouts`: closed-loop push segments stored as 'rollout' episodes, resumable."""

from __future__ import annotations

import numpy as np
import pytest

from dexmove.data import EpisodeStore
from dexmove.data.schema import REQUIRED
from dexmove.data.windows import WindowReader
from dexmove.nets.configs import PolicyConfig
from dexmove.training.specs import window_spec
from dexmove_app.evaluation.rollouts import RolloutConfig, record_rollouts
from dexmove_app.evaluation.trials import TrialConfig


class ScriptedBackend:
    """The skill with a scripted contact (behind the object) and force, and the replan motion planner."""

    def make_skill(self, method, options):
        from skills import get_skill
        from skills.dexmove.replan import ReplanPolicy
        from tests.skills.dexmove.test_skill import BehindContact, HoldForce

        return get_skill("move_object_to_pose", contact=BehindContact(0.1), force=HoldForce(),
                         policy=ReplanPolicy(), **options)


CFG = RolloutConfig(trials_per_object=2, keep="all", min_frames=8,
                    trial=TrialConfig(min_distance_m=0.05, max_distance_m=0.08, max_yaw_change_deg=5.0),
                    method_options={"max_recoveries": 0, "max_time_s": 3.0})


def test_rollouts_are_stored_as_episodes_and_resume_skips_finished_trials(tmp_path):
    out = tmp_path / "roll"
    first = record_rollouts(out, CFG, ScriptedBackend(), max_trials=1)
    assert first["trials"] == 1 and first["episodes"] >= 1
    store = EpisodeStore.open(out)
    assert {m["kind"] for m in store.metas} == {"rollout"}
    ep = store.episode(0)
    for name in REQUIRED["rollout"]:
        assert name in ep
    T = ep["obj_pose"].shape[0]
    assert T >= 8 and ep["wrist_pos_plan"].shape == (T, 3) and ep["point_cloud"].shape == (1024, 3)
    # the commands lead the measured wrist while pushing: they are not a copy of the measurement
    assert np.abs(ep["wrist_pos_plan"] - ep["wrist_pos"]).max() > 1e-4
    np.testing.assert_array_equal(ep["obj_init"], ep["obj_pose"][0])
    assert abs(ep["target"][2] - ep["obj_pose"][0, 2]) <= np.pi  # target yaw unwrapped next to the start
    assert store.meta(0)["outcome"] in ("success", "lost_contact", "slipped", "stalled", "timeout")
    done_before = store.done_units()
    second = record_rollouts(out, CFG, ScriptedBackend(), resume=True, max_trials=1)
    assert second["skipped_done"] == 1 and second["trials"] == 1
    after = EpisodeStore.open(out).done_units()
    assert len(after) == 2 and done_before < after
    # DexMove-Policy's windows read rollout episodes
    reader = WindowReader([out], window_spec("policy", PolicyConfig()), batch_size=2, split="all")
    assert reader.num_episodes == EpisodeStore.open(out).num_episodes


def test_rollouts_cli_rejects_bad_options_before_any_work(tmp_path):
    from typer.testing import CliRunner

    from dexmove_app.cli.main import app

    out = tmp_path / "r"
    r = CliRunner().invoke(app, ["record", "rollouts", "--out", str(out), "--keep", "some"])
    flat = " ".join(r.output.replace("│", " ").split())  # the error box may wrap the line
    assert r.exit_code == 2 and "'some' is not one of 'success', 'all'" in flat
    r = CliRunner().invoke(app, ["record", "rollouts", "--out", str(out), "--method", "nope"])
    assert r.exit_code == 2 and "unknown evaluation method 'nope'" in r.output
    r = CliRunner().invoke(app, ["record", "rollouts", "--out", str(out), "--method", "single_contact_push"])
    assert r.exit_code == 2 and "does not report its push segments" in r.output
    assert not (out / "zarr.json").exists()  # nothing was created for a rejected command


class DaggerBackend(ScriptedBackend):
    """A slow replan drives (the 'learner'), the default replan labels every chunk."""

    def make_skill(self, method, options):
        from skills import get_skill
        from skills.dexmove.dagger import DaggerPolicy
        from skills.dexmove.replan import ReplanConfig, ReplanPolicy
        from tests.skills.dexmove.test_skill import BehindContact, HoldForce

        policy = DaggerPolicy(ReplanPolicy(ReplanConfig(speed_m_s=0.02)), ReplanPolicy())
        return get_skill("move_object_to_pose", contact=BehindContact(0.1), force=HoldForce(), policy=policy,
                         **options)


def test_dagger_rollouts_store_the_experts_plan_as_label_at_every_planned_chunk(tmp_path):
    out = tmp_path / "dag"
    record_rollouts(out, CFG, DaggerBackend(), max_trials=1)
    store = EpisodeStore.open(out)
    assert {m["kind"] for m in store.metas} == {"relabel"}
    ep = store.episode(0)
    T = ep["obj_pose"].shape[0]
    labelled = np.flatnonzero(ep["has_label"])
    # one label per planned chunk (execute_steps 5), up to the chunk before the segment ended
    np.testing.assert_array_equal(labelled, 5 * np.arange(len(labelled)))
    assert labelled[-1] >= T - 6
    t = int(labelled[1])
    # the expert plans a faster push than the slow learner executes
    assert np.abs(ep["wrist_pos_label"][t] - ep["wrist_pos_plan"][t + 1:t + 6]).max() > 1e-4
    # p_hand_label is the forward kinematics of the label: its anchors sit near the measured hand
    assert np.linalg.norm(ep["p_hand_label"][t, 0] - ep["p_hand"][t], axis=-1).max() < 0.02
    reader = WindowReader([out], window_spec("policy", PolicyConfig()), batch_size=4096, split="all")
    b = next(reader.batches(epochs=1))
    eps = [store.episode(i) for i in range(store.num_episodes)]
    assert len(b["fut_mask"]) == sum(int(e["has_label"].sum()) for e in eps)  # only labelled frames
    labels = {tuple(np.round(v, 5)) for e in eps for v in e["wrist_pos_label"][e["has_label"], 0]}
    assert {tuple(np.round(v, 5)) for v in b["fut.wrist_pos_plan"][:, 0]} == labels


def test_dagger_policy_executes_the_learner_or_the_expert_and_checks_its_share():
    from hardware.errors import ConfigError
    from skills.dexmove.dagger import DaggerPolicy
    from skills.dexmove.planners import HandPlan

    def const(v):
        class P:
            def predict(self, history, target, forces, seed):
                return HandPlan(np.full((5, 16), v), np.full((5, 3), v), np.tile([1.0, 0, 0, 0, 1, 0], (5, 1)))
        return P()

    learner, expert = const(1.0), const(2.0)
    p = DaggerPolicy(learner, expert, 0.0).predict({}, np.zeros(3), np.zeros((5, 4)), 0)
    assert p.a_hand[0, 0] == 1.0 and p.expert is not None and p.expert.a_hand[0, 0] == 2.0
    mixed = DaggerPolicy(learner, expert, 0.5, seed=1)
    acts = [mixed.predict({}, np.zeros(3), np.zeros((5, 4)), 0).a_hand[0, 0] for _ in range(40)]
    assert 10 < acts.count(2.0) < 30 and mixed.expert_chunks + mixed.learner_chunks == 40
    with pytest.raises(ConfigError, match="expert_share"):
        DaggerPolicy(learner, expert, 1.5)


def test_relabel_recomputes_labels_from_the_recorded_states_and_drops_unsound_ones(tmp_path):
    from dexmove_app.evaluation.rollouts import relabel_store
    from skills.dexmove.replan import ReplanConfig, ReplanPolicy

    src = tmp_path / "dag"
    record_rollouts(src, CFG, DaggerBackend(), max_trials=1)
    before = EpisodeStore.open(src)
    n_before = sum(int(before.episode(i)["has_label"].sum()) for i in range(before.num_episodes))
    out = tmp_path / "re"
    # (the scripted push touches the object with no tactile contact: min_contacts 0 keeps those states)
    s = relabel_store(src, out, lambda: ReplanPolicy(ReplanConfig(markov=True)), "replan(markov)",
                      max_jump_rad=10.0, min_contacts=0)
    after = EpisodeStore.open(out)
    assert after.num_episodes == before.num_episodes == s["episodes"]
    assert s["labels"] == n_before and s["dropped"] == 0
    e0, e1 = before.episode(0), after.episode(0)
    np.testing.assert_array_equal(e0["obj_pose"], e1["obj_pose"])  # the states are kept
    np.testing.assert_array_equal(e1["has_label"], e0["has_label"])
    t = int(np.flatnonzero(e1["has_label"])[1])
    # the recomputed labels start next to the command of their frame
    assert np.abs(e1["wrist_pos_label"][t, 0] - e1["wrist_pos_plan"][t]).max() < 0.02
    for name, kw in (("jump", {"max_jump_rad": 1e-4, "min_contacts": 0}), ("contact", {"min_contacts": 5})):
        none = relabel_store(src, tmp_path / name, lambda: ReplanPolicy(ReplanConfig(markov=True)), "x", **kw)
        assert none["labels"] == 0 and none["dropped"] == n_before
        assert not EpisodeStore.open(tmp_path / name).episode(0)["has_label"].any()
    again = relabel_store(src, out, lambda: ReplanPolicy(ReplanConfig(markov=True)), "replan(markov)",
                          max_jump_rad=10.0, min_contacts=0, resume=True)
    assert again["skipped_done"] == after.num_episodes and again["episodes"] == 0

"""Closed-loop rollouts as training data: ``dexmove record rollouts``.

Trajectory synthesis (Sec. 3.1) produces open-loop episodes; a policy trained only on them never sees
the states its own small errors lead to in closed loop, and those errors compound. Here a planner
(by default ``replan``: the synthesis planner re-run on the measured state every chunk,
:mod:`skills.dexmove.replan`) runs the real skill in the simulator on seeded trials, and every push segment
(contact, then the 30 Hz loop until success, slip, lost contact...) becomes an episode of kind
``rollout``: the measured arrays, the commands being tracked (the ``_plan`` arrays), the contact hand
pose and the perceived cloud. By default only segments that ended in success are stored (a segment
that slipped teaches sliding). The trials come from :mod:`.trials` with another seed than the
benchmark's (``seed`` 1 here, 0 in ``dexmove eval``), so training never sees an evaluation trial.

A trial is a work unit: the store commits in trial order and ``resume`` skips finished trials, so a
killed run continues where it stopped (the same guarantees as synthesis). Trials run here, in spawn
processes or as Ray tasks (:mod:`.workers`), and the store's content is the same on each path.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from dexmove.data import Episode, EpisodeStore
from dexmove.data.schema import LABEL_HORIZON as H
from dexmove.data.schema import LABEL_NAMES as LABEL_NAMES_SET
from dexmove.data.schema import POINT_CLOUD_SIZE
from dexmove.hand_model import kinematic_hand
from hardware.errors import ConfigError, check_choice
from hardware.geometry import mat_to_quat, rot6d_to_mat, wrap_angle
from hardware.rig import PERCEPTIONS, Perception
from hardware.scene import Scene

from .backend import SkillBackend
from .trials import TrialConfig, TrialSpec, generate_trials, trial_scene
from .workers import run_jobs


@dataclass(frozen=True)
class RolloutConfig:
    """What is rolled out (metres, radians; trial ranges in :class:`TrialConfig`'s units)."""

    method: str = "replan"
    scene: str = "default"
    trials_per_object: int = 50
    seed: int = 1
    """Trial seed (the benchmark uses 0)."""
    trial: TrialConfig = field(default_factory=TrialConfig)
    method_options: dict[str, Any] = field(default_factory=lambda: {"max_recoveries": 5})
    keep: Literal["success", "all"] = "success"
    min_frames: int = 12
    """Shorter segments are not stored (the policy reads T_p + T_f frames)."""
    perception: Perception = "camera"
    """Where the skill's object clouds come from (:data:`hardware.rig.Perception`)."""

    def __post_init__(self) -> None:
        check_choice(self.perception, PERCEPTIONS, "perception")
        if self.trials_per_object < 1:
            raise ConfigError(f"trials_per_object must be >= 1, got {self.trials_per_object}")
        if self.keep not in ("success", "all"):
            raise ConfigError(f"keep must be 'success' or 'all', got {self.keep!r}")

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["producer"] = "rollouts"
        if d["perception"] == "model":  # stores made before camera perception became the default resume
            del d["perception"]
        return d


class _SegmentRecorder:
    """The skill's ``PushRecorder``: buffers each push segment's observations (and expert labels)."""

    def __init__(self) -> None:
        self.segments: list[dict[str, Any]] = []
        self._cur: dict[str, Any] | None = None

    def contact(self, cloud_m, contact_hand) -> None:
        self._cur = {"cloud": np.asarray(cloud_m, np.float32), "contact_hand": np.asarray(contact_hand, np.float32),
                     "obs": [], "labels": {}}

    def step(self, obs) -> None:
        if self._cur is not None:
            self._cur["obs"].append(obs)

    def label(self, plan, forces) -> None:
        """The expert's plan (``skills.dexmove.planners.HandPlan``) and the force plan (T_f, 4) it was given, for
        the state of the last observation."""
        if self._cur is not None and self._cur["obs"]:
            self._cur["labels"][len(self._cur["obs"]) - 1] = (plan, np.asarray(forces, np.float32))

    def end(self, outcome: str) -> None:
        if self._cur is not None:
            self._cur["outcome"] = outcome
            self.segments.append(self._cur)
        self._cur = None


def segment_arrays(seg: dict[str, Any], target: np.ndarray) -> dict[str, np.ndarray]:
    """Schema arrays of one recorded segment (``target`` (3,) x, y, yaw with yaw unwrapped near the start).
    The observations are the skill's (``Observation.arrays()`` gives each frame under the dataset's names)."""
    per = [o.arrays() for o in seg["obs"]]
    arrays = {k: np.stack([p[k] for p in per]) for k in per[0]}
    obj = arrays["obj_pose"].astype(float)
    tgt = np.asarray(target, float).copy()
    tgt[2] = obj[0, 2] + float(wrap_angle(tgt[2] - obj[0, 2]))
    final = obj[-1]
    arrays.update(target=tgt, obj_init=obj[0], contact_hand=seg["contact_hand"],
                  point_cloud=_fixed_cloud(seg["cloud"]),
                  final_error=np.array([np.hypot(*(final[:2] - tgt[:2])), abs(final[2] - tgt[2])]),
                  success=np.bool_(seg["outcome"] == "success"))
    if seg.get("labels"):
        arrays.update(label_arrays(seg["labels"], len(per)))
    return arrays


def label_arrays(labels: dict[int, tuple[Any, np.ndarray]], num_frames: int) -> dict[str, np.ndarray]:
    """The ``*_label`` step-arrays (schema ``LABEL_ARRAYS``) of a segment of ``num_frames`` frames from
    ``labels`` {frame: (expert HandPlan, force plan (T_f, 4) m)}; plans longer than the label horizon H
    are cut, shorter ones repeat their last frame."""

    hand = kinematic_hand()
    out = {"has_label": np.zeros(num_frames, bool), "a_hand_label": np.zeros((num_frames, H, 16), np.float32),
           "wrist_pos_label": np.zeros((num_frames, H, 3), np.float32),
           "wrist_rot6d_label": np.zeros((num_frames, H, 6), np.float32),
           "p_hand_label": np.zeros((num_frames, H, 16, 3), np.float32),
           "force_label": np.zeros((num_frames, H, 4), np.float32)}
    for t, (plan, forces) in labels.items():
        idx = np.minimum(np.arange(H), plan.horizon - 1)
        g = np.asarray(forces, np.float32).reshape(-1, 4)
        out["has_label"][t] = True
        out["a_hand_label"][t] = plan.a_hand[idx]
        out["wrist_pos_label"][t] = plan.wrist_pos[idx]
        out["wrist_rot6d_label"][t] = plan.wrist_rot6d[idx]
        out["force_label"][t] = g[np.minimum(np.arange(H), len(g) - 1)]
        for k, i in enumerate(idx):
            q = np.concatenate([plan.wrist_pos[i], mat_to_quat(rot6d_to_mat(plan.wrist_rot6d[i])), plan.a_hand[i]])
            out["p_hand_label"][t, k] = hand.anchors(q)
    return out


def _fixed_cloud(cloud: np.ndarray) -> np.ndarray:

    if len(cloud) == POINT_CLOUD_SIZE:
        return cloud
    idx = np.random.default_rng(0).choice(len(cloud), POINT_CLOUD_SIZE, replace=len(cloud) < POINT_CLOUD_SIZE)
    return cloud[idx]


def run_rollout(trial: TrialSpec, unit_id: int, cfg: RolloutConfig, backend: SkillBackend,
                scene: Scene) -> dict[str, Any]:
    """One trial on a fresh simulated rig: its storable segments and statistics."""
    from hardware.sim import (  # lazy: the simulator loads only when something is simulated
        SimRigSettings,
        build_sim_rig,
    )

    from .methods import (
        get_method,  # lazy: dexmove_app.evaluation.methods takes about 0.6 s to import; only this path needs it
    )

    method = get_method(cfg.method)
    world, rig = build_sim_rig(SimRigSettings(seed=trial.sim_seed, perception=cfg.perception),
                               scene=trial_scene(scene, trial))
    rec = _SegmentRecorder()
    goal = {"object": trial.object, "x": trial.target.x, "y": trial.target.y, "yaw": trial.target.yaw}
    with rig:
        skill = backend.make_skill(method, {**method.options, **cfg.method_options, "recorder": rec})
        res = skill.run(rig, goal)
    target = np.array([trial.target.x, trial.target.y, trial.target.yaw])
    keep = []
    for k, seg in enumerate(rec.segments):
        if len(seg["obs"]) < cfg.min_frames or (cfg.keep == "success" and seg["outcome"] != "success"):
            continue
        arrays = segment_arrays(seg, target)
        arrays["unit_id"] = np.int64(unit_id)
        keep.append((arrays, {"object": trial.object, "trial": trial.key, "segment": k,
                              "outcome": seg["outcome"], "method": cfg.method}))
    stats = {"trial": trial.key, "success": res.status == "succeeded", "segments": len(rec.segments),
             "kept": len(keep), "frames": int(sum(len(s["obs"]) for s in rec.segments))}
    return {"unit_id": unit_id, "episodes": keep, "stats": stats}


def _work(job: tuple[TrialSpec, int, RolloutConfig, SkillBackend]) -> dict[str, Any]:
    from ..rig import (
        load_scene_arg,  # lazy: dexmove_app.rig takes about 0.6 s to import; only this path needs it
    )

    trial, unit_id, cfg, backend = job
    return run_rollout(trial, unit_id, cfg, backend, load_scene_arg(cfg.scene))


def record_rollouts(out: str | Path, cfg: RolloutConfig, backend: SkillBackend, workers: int = 1,
                    resume: bool = False, progress: Callable[[dict[str, Any]], None] | None = None,
                    max_trials: int | None = None, ray: str | None = None) -> dict[str, Any]:
    """Roll out ``cfg`` into the store at ``out`` (created, or continued with ``resume``); a summary.
    ``workers`` processes, or Ray tasks with ``ray`` (:func:`.workers.run_jobs`); the store is the same."""
    from ..rig import (
        load_scene_arg,  # lazy: dexmove_app.rig takes about 0.6 s to import; only this path needs it
    )
    from .methods import (
        get_method,  # lazy: dexmove_app.evaluation.methods takes about 0.6 s to import; only this path needs it
    )

    if workers < 1:
        raise ConfigError(f"workers must be >= 1, got {workers}")
    method = get_method(cfg.method)  # unknown methods fail before the store is created
    if method.skill != "move_object_to_pose":
        raise ConfigError(f"method {cfg.method!r} runs skill {method.skill!r}, which does not report its push "
                          f"segments; rollouts need a 'move_object_to_pose' method (e.g. replan)")
    scene = load_scene_arg(cfg.scene)
    trials = generate_trials(scene, None, cfg.trials_per_object, cfg.seed, cfg.trial)
    # interleave objects so a partial run covers every object
    order = sorted(range(len(trials)), key=lambda i: (trials[i].index, trials[i].object))
    store = EpisodeStore.create(out, cfg.to_dict(), exist_ok=resume)
    done = store.done_units()
    todo = [(trials[i], i) for i in order if i not in done]
    if max_trials is not None:
        todo = todo[:max_trials]
    summary = {"trials": 0, "succeeded": 0, "episodes": 0, "frames": 0, "skipped_done": len(done)}
    try:
        for res in run_jobs(_work, [(t, u, cfg, backend) for t, u in todo], workers, ray, ordered=True):
            for k, (arrays, meta) in enumerate(res["episodes"]):
                kind = "relabel" if "has_label" in arrays else "rollout"
                store.append(Episode(kind, arrays, meta),
                             res["stats"] if k == len(res["episodes"]) - 1 else None)
                summary["frames"] += int(arrays["obj_pose"].shape[0])
            if not res["episodes"]:
                store.mark_unit(res["unit_id"], False, res["stats"])
            summary["trials"] += 1
            summary["succeeded"] += int(res["stats"]["success"])
            summary["episodes"] += len(res["episodes"])
            if progress is not None:
                progress(res["stats"])
    finally:
        store.close()
    summary["store_episodes"] = EpisodeStore.open(out).num_episodes
    return summary


def relabel_store(src: str | Path, out: str | Path, expert_factory: Callable[[], Any], expert_name: str,
                  max_jump_rad: float = 0.3, min_contacts: int = 1, history_frames: int = 5,
                  resume: bool = False, progress: Callable[[int, int], None] | None = None) -> dict[str, Any]:
    """A copy of the ``relabel`` episodes of ``src`` whose labels a fresh expert recomputes from each
    labelled frame's recorded state (``dexmove data relabel``): the states a learned policy visited are
    kept, the expert (``expert_factory()``, a :class:`skills.dexmove.planners.MotionPolicy` with ``set_object``)
    can be changed without rolling out again. Each episode's expert sees the stored cloud at ``obj_init``,
    the ``history_frames`` (T_p) frames up to the labelled one (padded by repeating the first), the episode's target and the
    force plan the original expert was given (``force_label``). A label is dropped (``has_label`` False)
    where fewer than ``min_contacts`` fingers touch the object or the label moves a joint more than
    ``max_jump_rad`` from the current command: states the expert has no sound answer for (after a lost
    contact its IK swings the fingers by up to 1.6 rad; 10 % of the labels of dagger_v2 jumped > 0.3 rad).
    ``resume`` continues a partial copy (the source order is fixed, so the episodes already copied are
    skipped)."""
    source = EpisodeStore.open(src)
    cfg = {"producer": "relabel", "source": str(Path(src).resolve()), "source_hash": source.attrs.get("config_hash"),
           "expert": expert_name, "max_jump_rad": max_jump_rad, "min_contacts": min_contacts}
    dst = EpisodeStore.create(out, cfg, exist_ok=resume)
    todo = [i for i in range(source.num_episodes) if source.kind(i) == "relabel"]
    skip = dst.num_episodes
    summary = {"episodes": 0, "labels": 0, "dropped": 0, "skipped_done": skip}
    try:
        for n, i in enumerate(todo):
            if n < skip:
                continue
            ep = source.episode(i)
            expert = expert_factory()
            expert.set_object(ep["point_cloud"], ep["obj_init"])
            labels = {}
            for t in np.flatnonzero(ep["has_label"]):
                idx = np.clip(np.arange(t - history_frames + 1, t + 1), 0, None)
                hist = {k: ep[k][idx] for k in ("obj_pose", "a_hand", "wrist_pos", "wrist_rot6d", "a_hand_plan",
                                                "wrist_pos_plan", "wrist_rot6d_plan", "in_contact", "contact_pos",
                                                "force")}
                forces = ep["force_label"][t]
                plan = expert.predict(hist, ep["target"], forces, seed=0)
                jump = float(np.abs(plan.a_hand - ep["a_hand_plan"][t]).max())
                if int(ep["in_contact"][t].sum()) < min_contacts or jump > max_jump_rad:
                    summary["dropped"] += 1
                    continue
                labels[int(t)] = (plan, forces)
            arrays = {k: v for k, v in ep.items() if k not in LABEL_NAMES_SET}
            if labels:
                arrays.update(label_arrays(labels, int(ep["obj_pose"].shape[0])))
            else:  # every label dropped: the episode is kept (its history) with has_label all False
                arrays.update({k: np.zeros_like(ep[k]) for k in LABEL_NAMES_SET})
            dst.append(Episode("relabel", arrays, {**source.meta(i), "relabelled_by": expert_name, "source_episode": i}),
                       {"source_episode": i})
            summary["episodes"] += 1
            summary["labels"] += len(labels)
            if progress is not None:
                progress(n + 1, len(todo))
    finally:
        dst.close()
    return summary


__all__ = ["RolloutConfig", "label_arrays", "record_rollouts", "relabel_store", "run_rollout", "segment_arrays"]

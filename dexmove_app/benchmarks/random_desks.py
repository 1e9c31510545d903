"""``dexmove bench tasks --random N``: the task layer on seeded random desks nobody tuned for.

Desk ``i`` is :func:`hardware.scene.desks.random_desk` of seed ``(seed, i)``; its tasks are the random layout
and a few single commands of :func:`tasks.random_tasks.random_tasks`. Every task runs on a fresh simulated
rig from the desk's initial poses, with the default skill (or ``skill``), and is **judged on the simulator's
true final state**, not on the executor's own report:

* success - every goal within the paper's tolerance of its target (relative to where it started; yaw free
  for upright cylinders), every other object within ``DISTURBED_M`` / ``DISTURBED_DEG`` of where it was
  (parked ones put back), nothing toppled, no goal for an object the task did not name;
* ``neighbours_disturbed`` - tasks that left an object without a goal moved (or turned) past those limits;
* ``toppled`` - tasks after which an object is tilted more than ``TOPPLED_DEG``;
* ``refused`` - tasks the planner refused (no order of moves found) before anything moved;
* ``wrong_object`` - tasks whose goals move an object the task did not name (a substitution).

Each finished task is appended to ``OUT/results.jsonl`` (resumable, like ``dexmove eval``); each failed one
also gets ``OUT/failures/<desk>_<task>/`` with the scene file, a layout file for ``dexmove tidy`` and
``task.json`` (the command, the report, the true final poses).
"""

from __future__ import annotations

import json
import math
import multiprocessing as mp
import re
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml

from dexmove_app.evaluation.results import ResultsFile
from hardware.errors import ConfigError
from hardware.geometry import Pose2D
from hardware.interfaces.arm import ArmKind
from hardware.rig import Perception
from hardware.scene.desks import DeskConfig, random_desk, write_scene
from hardware.scene.schema import CylinderObject, Scene
from hardware.sim import SimRigSettings, build_sim_rig
from skills.move_goal import MoveGoal, is_success
from tasks import ExecutorConfig, TaskExecutor, run_command
from tasks.planner import PlanningError
from tasks.random_tasks import RandomTask, random_tasks

__all__ = ["DISTURBED_DEG", "DISTURBED_M", "TOPPLED_DEG", "judge", "run_random_desks", "run_task"]

DISTURBED_M = 0.02
DISTURBED_DEG = 10.0
"""An object without a goal that ends farther than this from its start is disturbed."""
TOPPLED_DEG = 30.0
WORKER_TASKS = 40
"""Tasks a worker process runs before it is replaced (native memory of finished rigs)."""


def judge(scene: Scene, start: dict[str, Pose2D], final: dict[str, Pose2D], tilt_deg: dict[str, float],
          goals: list[MoveGoal], named: tuple[str, ...]) -> dict[str, Any]:
    """Per object: start, final, goal, status (placed, failed, restored... as far as the true state says)."""
    last = {g.object: g for g in goals}
    objects: dict[str, Any] = {}
    for name in scene.object_names:
        s, f = start[name], final[name]
        yaw_free = isinstance(scene.object(name), CylinderObject)
        row: dict[str, Any] = {"start": _xyd(s), "final": _xyd(f), "tilt_deg": round(tilt_deg[name], 1)}
        if tilt_deg[name] > TOPPLED_DEG:
            row["status"] = "toppled"
        elif name in last:
            g = last[name].model_copy(update={"yaw_free": last[name].yaw_free or yaw_free})
            row["goal"] = _xyd(g.pose)
            row["status"] = "placed" if is_success(s, g, f) else "failed"
        else:
            moved = f.distance_to(s) > DISTURBED_M or (
                not yaw_free and abs(math.degrees(s.yaw_error_to(f))) > DISTURBED_DEG)
            row["status"] = "disturbed" if moved else "untouched"
        objects[name] = row
    statuses = [r["status"] for r in objects.values()]
    wrong = sorted(set(last) - set(named))
    return {"objects": objects, "wrong_object": wrong,
            "success": bool(goals) and not wrong and all(s in ("placed", "untouched") for s in statuses),
            "goals": len(last), "goals_reached": sum(r["status"] == "placed" for r in objects.values()),
            "disturbed": [n for n, r in objects.items() if r["status"] == "disturbed"],
            "toppled": [n for n, r in objects.items() if r["status"] == "toppled"]}


def _xyd(p: Pose2D) -> list[float]:
    return [round(p.x, 4), round(p.y, 4), round(math.degrees(p.yaw), 2)]


def run_task(task: RandomTask, sim_seed: int, skill: str | None = None,
             skill_options: dict[str, Any] | None = None, arm: ArmKind = "floating",
             perception: Perception = "camera") -> dict[str, Any]:
    """Run ``task`` on a fresh simulated rig and judge it on the true final state (a JSON-ready record)."""
    world, rig = build_sim_rig(SimRigSettings(seed=sim_seed, perception=perception, arm=arm), scene=task.scene)
    cfg = ExecutorConfig(skill=skill, skill_options=dict(skill_options or {}))
    wall0 = time.perf_counter()
    rec: dict[str, Any] = {"key": task.key, "task_kind": task.kind, "text": task.text, "named": list(task.named),
                           "categories": _categories(task.scene)}
    with rig:
        start = {n: world.object_pose(n).to_pose2d() for n in task.scene.object_names}
        sim0 = rig.clock.now()
        ex = TaskExecutor(rig, cfg)
        goals: list[MoveGoal] = []
        try:
            if task.kind == "layout":
                goals = task.layout.goals()
                report = ex.run(goals)
            else:
                parsed, report = run_command(rig, task.text, executor=ex)
                goals = list(parsed.goals)
            rec.update(executor_success=report.success, message=report.message,
                       steps=[r.to_dict() for r in report.results], skill=report.skill,
                       refused=report.status == "refused")
        except PlanningError as exc:
            rec.update(executor_success=False, message=str(exc), steps=[], refused=True)
        except ConfigError as exc:  # the command, parsed on the tracked poses, asks for what cannot be (bad input)
            rec.update(executor_success=False, message=f"rejected: {exc}", steps=[], refused=False, rejected=True)
        rec["sim_s"] = round(rig.clock.now() - sim0, 3)
        final = {n: world.object_pose(n).to_pose2d() for n in task.scene.object_names}
        tilt = {n: math.degrees(world.object_pose(n).tilt) for n in task.scene.object_names}
    rec.update(judge(task.scene, start, final, tilt, goals, task.named))
    rec["wall_s"] = round(time.perf_counter() - wall0, 3)
    return rec


def _categories(scene: Scene) -> dict[str, str]:
    """Object name -> its desk category (from the scene description ``... (flat, tall, ...)``)."""
    m = re.search(r"\(([^)]*)\)\s*$", scene.description or "")
    kinds = [k.strip() for k in m.group(1).split(",")] if m else []
    return {o.name: (kinds[i] if i < len(kinds) else "") for i, o in enumerate(scene.objects)}


def _desk_seed(seed: int, i: int) -> int:
    return int(seed) * 100_003 + int(i)


def build_tasks(desks: int, seed: int, mesh_dir: Path, commands: int = 2,
                config: DeskConfig | None = None) -> list[tuple[RandomTask, int]]:
    """Every task of ``desks`` random desks with the simulation seed each runs with."""
    out = []
    for i in range(desks):
        s = _desk_seed(seed, i)
        scene = random_desk(s, config, mesh_dir=mesh_dir)
        out += [(t, s) for t in random_tasks(scene, s, commands)]
    return out


def _work(job: tuple[RandomTask, int, str | None, dict[str, Any], ArmKind, Perception]) -> dict[str, Any]:
    return run_task(*job)


def run_random_desks(desks: int, seed: int = 0, out: str | Path = "runs/random_desks", workers: int = 1,
                     commands: int = 2, skill: str | None = None, skill_options: dict[str, Any] | None = None,
                     on_task: Callable[[int, int, dict[str, Any]], None] | None = None,
                     arm: ArmKind = "floating", perception: Perception = "camera") -> dict[str, Any]:
    """Run (or resume) the benchmark; the summary (JSON-ready). ``on_task(done, total, record)`` per task."""
    if desks < 1 or workers < 1:
        raise ConfigError(f"--random and --workers must be >= 1, got {desks} and {workers}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    tasks = build_tasks(desks, seed, out / "meshes", commands)
    identity = {"bench": "random_desks", "desks": desks, "seed": seed, "commands": commands, "skill": skill,
                "skill_options": skill_options or {}}
    if arm != "floating":  # files written before the arm option resume unchanged
        identity["arm"] = arm
    if perception != "model":  # files written before camera perception became the default resume unchanged
        identity["perception"] = perception
    store = ResultsFile.open(out / "results.jsonl", identity)
    done = dict(store.done)
    by_key = {t.key: t for t, _ in tasks}
    todo = [(t, s, skill, skill_options or {}, arm, perception) for t, s in tasks if t.key not in done]

    def finished(rec: dict[str, Any]) -> None:
        done[rec["key"]] = rec
        store.append(rec)
        if not rec["success"]:
            _write_failure(out / "failures", by_key[rec["key"]], rec)
        if on_task is not None:
            on_task(len(done), len(tasks), rec)

    if workers == 1 or len(todo) <= 1:
        for job in todo:
            finished(_work(job))
    else:
        with mp.get_context("spawn").Pool(min(workers, len(todo)), maxtasksperchild=WORKER_TASKS) as pool:
            for rec in pool.imap_unordered(_work, todo):
                finished(rec)
    return {**summarize([done[t.key] for t, _ in tasks], desks, seed, out), "perception": perception}


def summarize(records: list[dict[str, Any]], desks: int, seed: int, out: Path) -> dict[str, Any]:
    n = len(records)
    per: dict[str, list[int]] = {}
    for r in records:
        for name, row in r["objects"].items():
            if "goal" in row:
                kind = r["categories"].get(name, "") or "other"
                cell = per.setdefault(kind, [0, 0])
                cell[0] += row["status"] == "placed"
                cell[1] += 1
    goals = sum(r["goals"] for r in records)
    return {
        "desks": desks, "seed": seed, "tasks": n,
        "task_success": round(sum(r["success"] for r in records) / n, 4) if n else None,
        "goals_reached": round(sum(r["goals_reached"] for r in records) / goals, 4) if goals else None,
        "neighbours_disturbed": round(sum(bool(r["disturbed"]) for r in records) / n, 4) if n else None,
        "toppled": round(sum(bool(r["toppled"]) for r in records) / n, 4) if n else None,
        "refused": round(sum(r["refused"] for r in records) / n, 4) if n else None,
        "rejected": round(sum(r.get("rejected", False) for r in records) / n, 4) if n else None,
        "wrong_object": sum(bool(r["wrong_object"]) for r in records),
        "mean_task_s": round(sum(r["sim_s"] for r in records) / n, 2) if n else None,
        "wall_s": round(sum(r["wall_s"] for r in records), 1),
        "per_category": {k: {"goals": v[1], "reached": round(v[0] / v[1], 4)} for k, v in sorted(per.items())},
        "by_kind": {k: round(sum(r["success"] for r in records if r["task_kind"] == k) /
                             max(1, sum(r["task_kind"] == k for r in records)), 4) for k in ("layout", "command")},
        "failures": [{"key": r["key"], "text": r["text"], "message": r["message"], "disturbed": r["disturbed"],
                      "toppled": r["toppled"], "failed": [n for n, o in r["objects"].items() if o["status"] == "failed"]}
                     for r in records if not r["success"]],
        "out": str(out),
    }


def _write_failure(root: Path, task: RandomTask, rec: dict[str, Any]) -> None:
    """The scene, a layout ``dexmove tidy`` replays and the record of a failed task."""
    folder = root / re.sub(r"[^a-z0-9]+", "_", task.key.lower()).strip("_")
    scene_file = write_scene(task.scene, folder / "scene.yaml")
    targets = task.targets if task.kind == "layout" else {  # a command: the goals it was read as
        n: Pose2D(o["goal"][0], o["goal"][1], math.radians(o["goal"][2])) for n, o in rec["objects"].items() if "goal" in o}
    layout = {"scene": scene_file.name,
              "targets": {n: [round(p.x, 4), round(p.y, 4), round(math.degrees(p.yaw), 2)] for n, p in targets.items()}}
    (folder / "layout.yaml").write_text(
        f"# replay: dexmove tidy {folder / 'layout.yaml'}" + (f"   (or: dexmove run {task.text!r} --scene "
                                                              f"{scene_file})" if task.text else "") + "\n"
        + yaml.safe_dump(layout, sort_keys=False), encoding="utf-8")
    (folder / "task.json").write_text(json.dumps(rec, indent=1), encoding="utf-8")

"""Execution benchmark: every goal-producing command of the command set, parsed and run end to end.

For each command with expected goals (and no context), a fresh rig is built on its scene by the caller's
``make_rig(scene)``, the command is parsed against the tracked poses and executed with the skill. Reported:
the fraction of commands that succeeded (every goal reached by the success rule of Sec. 5.1 *and* every
parked or disturbed object back), per kind, the failures (planning or execution, with the task's summary
line) and the simulated and wall time.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hardware.errors import ConfigError
from hardware.rig import Rig
from hardware.scene import Scene, load_scene, resolve_scene

from .executor import ExecutorConfig, TaskExecutor
from .parse_bench import COMMANDS_FILE, load_commands
from .parsing import parse_command

__all__ = ["run_execution_bench"]


def run_execution_bench(make_rig: Callable[[Scene], Rig], path: str | Path = COMMANDS_FILE,
                        config: ExecutorConfig | None = None, limit: int | None = None,
                        progress: Callable[[int, int, dict[str, Any]], None] | None = None) -> dict[str, Any]:
    commands, _ = load_commands(path)
    todo = [c for c in commands if "goals" in c and not c.get("context")][:limit]
    scenes: dict[str, Scene] = {}
    rows: list[dict[str, Any]] = []
    for i, c in enumerate(todo):
        scene = scenes.setdefault(str(c["scene"]), load_scene(resolve_scene(str(c["scene"]))))
        rig = make_rig(scene)
        t0 = time.perf_counter()
        row: dict[str, Any] = {"text": c["text"], "scene": c["scene"], "kind": c.get("kind", "other")}
        with rig:
            sim0 = rig.clock.now()
            ex = TaskExecutor(rig, config)
            try:
                report = ex.run(parse_command(c["text"], ex.scene_state()).goals)
                row.update(success=report.success, steps=len(report.results), final=report.final,
                           status=report.status, message=report.message)
            except ConfigError as exc:  # no plan (or a goal the skill rejects) before anything moved
                row.update(success=False, error=str(exc))
            row["sim_s"] = rig.clock.now() - sim0
        row["wall_s"] = time.perf_counter() - t0
        rows.append(row)
        if progress is not None:
            progress(i + 1, len(todo), row)
    kinds: dict[str, list[int]] = {}
    for r in rows:
        k = kinds.setdefault(r["kind"], [0, 0])
        k[0] += r["success"]
        k[1] += 1
    n = len(rows)
    return {"success_rate": sum(r["success"] for r in rows) / n if n else 0.0, "n": n,
            "by_kind": {k: round(v[0] / v[1], 3) for k, v in sorted(kinds.items())},
            "failures": [{k: r[k] for k in ("text", "scene")} | {"why": r.get("error") or r.get("message"),
                                                                  "final": r.get("final")}
                         for r in rows if not r["success"]],
            "sim_s": sum(r["sim_s"] for r in rows), "wall_s": sum(r["wall_s"] for r in rows)}

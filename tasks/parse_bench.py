"""The parse benchmark: a command set with expected goals (``tasks/data/commands.yaml``), scored per command.

A command is right when the parser returns goals for the same objects in the same order, each within
``tolerance.pos_m`` and ``tolerance.yaw_deg`` (yaw ignored for cylinders), or when an error was expected
and the parser raised it (``clarify``: a ClarificationError, naming exactly ``candidates`` if given;
``config``: any other ConfigError). ``dexmove bench parse`` prints ``{"accuracy", "n"}``.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

from hardware.errors import ConfigError
from hardware.geometry import Pose2D
from hardware.scene import Scene, load_scene, resolve_scene
from hardware.scene.schema import CylinderObject
from hardware.scene.yamlio import YamlFileError, read_yaml_file
from skills.move_goal import wrap_angle

from .goals import ClarificationError, SceneState
from .parsing import GoalParser, get_parser, parse_command

__all__ = ["COMMANDS_FILE", "load_commands", "run_parse_bench"]

COMMANDS_FILE = Path(__file__).resolve().parent / "data" / "commands.yaml"


def load_commands(path: str | Path = COMMANDS_FILE) -> tuple[list[dict[str, Any]], dict[str, float]]:
    """The commands and the tolerance of a command file; ConfigError naming the entry when malformed."""
    path = Path(path)
    doc = read_yaml_file(path, YamlFileError, "command set")
    doc.refuse_duplicates(YamlFileError)
    data = doc.data
    if not isinstance(data, dict) or not isinstance(data.get("commands"), list):
        raise ConfigError(f"{path}: expected a mapping with a list 'commands'")
    for i, c in enumerate(data["commands"]):
        if not isinstance(c, dict) or "text" not in c or "scene" not in c or ("goals" in c) == ("error" in c):
            raise ConfigError(f"{path}: commands[{i}]: needs text, scene and exactly one of goals, error; got "
                              f"{c!r}"[:500])
        if not isinstance(c["text"], str) or not isinstance(c["scene"], str):
            raise ConfigError(f"{path}: commands[{i}]: text and scene must be text, got {c['text']!r}, {c['scene']!r}"
                              [:500])
    tol = data.get("tolerance", {"pos_m": 0.02, "yaw_deg": 5.0})
    out = {}
    for key in ("pos_m", "yaw_deg"):
        value = tol.get(key) if isinstance(tol, dict) else None
        if isinstance(value, bool) or not isinstance(value, int | float) or not 0 < value < math.inf:
            raise ConfigError(f"{path}: tolerance.{key} must be a number > 0, got {value!r}"[:300])
        out[key] = float(value)
    return data["commands"], out


def _state(scene: Scene, context: dict[str, Any] | None) -> SceneState:
    state = SceneState(scene)
    context = context or {}
    for name, pose in (context.get("poses") or {}).items():
        state.record_move(name, Pose2D.from_degrees(*pose))
    state.last_object = scene.object(context["last"]).name if context.get("last") else None
    return state


def _score(cmd: dict[str, Any], scene: Scene, parser: GoalParser, tol: dict[str, float]) -> tuple[bool, str]:
    try:
        got = parse_command(cmd["text"], _state(scene, cmd.get("context")), parser)
    except ClarificationError as exc:
        if cmd.get("error") != "clarify":
            return False, f"unexpected clarification: {exc}"
        want = cmd.get("candidates")
        if want is not None and sorted(want) != sorted(exc.candidates):
            return False, f"candidates {exc.candidates}, expected {want}"
        return True, ""
    except ConfigError as exc:
        return cmd.get("error") == "config", f"error: {exc}"
    if "error" in cmd:
        return False, f"expected a {cmd['error']} error, got {[g.to_dict() for g in got.goals]}"
    want = cmd["goals"]
    if len(want) != len(got.goals):
        return False, f"{len(got.goals)} goals, expected {len(want)}: {[g.to_dict() for g in got.goals]}"
    for (name, x, y, yaw_deg), g in zip(want, got.goals, strict=True):
        obj = scene.object(name)
        if g.object != obj.name:
            return False, f"object {g.object!r}, expected {obj.name!r}"
        pos = math.hypot(g.x - x, g.y - y)
        yaw = 0.0 if isinstance(obj, CylinderObject) else abs(math.degrees(wrap_angle(g.yaw - math.radians(yaw_deg))))
        if pos > tol["pos_m"] or yaw > tol["yaw_deg"]:
            return False, (f"{g.object} at ({g.x:.3f}, {g.y:.3f}, {g.yaw_deg:.1f} deg), expected ({x}, {y}, {yaw_deg}): "
                           f"off by {pos * 100:.1f} cm, {yaw:.1f} deg")
    return True, ""


def run_parse_bench(path: str | Path = COMMANDS_FILE, parser: str | GoalParser = "offline",
                    **parser_options: Any) -> dict[str, Any]:
    """Score ``parser`` on the command set: accuracy, n, per-kind accuracy, the failures, time per command."""
    commands, tol = load_commands(path)
    p = parser if isinstance(parser, GoalParser) else get_parser(parser, **parser_options)
    scenes: dict[str, Scene] = {}
    right = 0
    failures = []
    kinds: dict[str, list[int]] = {}
    t0 = time.perf_counter()
    for cmd in commands:
        key = str(cmd["scene"])
        if key not in scenes:
            scenes[key] = load_scene(resolve_scene(key))
        ok, why = _score(cmd, scenes[key], p, tol)
        right += ok
        k = kinds.setdefault(str(cmd.get("kind", "other")), [0, 0])
        k[0] += ok
        k[1] += 1
        if not ok:
            failures.append({"text": cmd["text"], "scene": key, "why": why})
    n = len(commands)
    return {"accuracy": right / n if n else 0.0, "n": n, "correct": right, "scenes": sorted(scenes),
            "by_kind": {k: round(v[0] / v[1], 3) for k, v in sorted(kinds.items())}, "failures": failures,
            "ms_per_command": 1000 * (time.perf_counter() - t0) / max(n, 1)}

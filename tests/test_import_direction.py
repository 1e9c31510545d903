"""Imports point one way: hardware <- dexmove (the stack) <- skills <- tasks <- dexmove_app (the shell).

Every module under the five packages is parsed with :mod:`ast` (nothing is imported). Every import counts,
wherever it sits: at module level, inside a function, under ``TYPE_CHECKING``, or through
``importlib.import_module("...")`` with a literal name. Names are resolved to absolute modules (relative
imports, ``from pkg import submodule``). Three kinds of check:

* **direction** (:func:`violations`): a module imports only its own layer or the layers below, and
  skills and tasks use only the hardware *interfaces* (:data:`HARDWARE_API`);
* **reach** (:func:`reach`): following every import inside the repository, transitively, no module of
  ``skills`` or ``tasks`` reaches the simulator (``hardware.sim``), a concrete driver or the synthesis
  package - a skill runs on a robot that has no simulator;
* **lazy imports** (:func:`unexplained_lazy_imports`): an import inside a function is there to avoid a
  heavy or optional dependency at import time, and says which in a comment on its line (or the line above).
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAYERS = ("hardware", "dexmove", "skills", "tasks", "dexmove_app")
"""Bottom to top: a module may import its own layer and the ones before it."""
PACKAGES = LAYERS

CONCRETE_DEVICES = ("hardware.sim", "hardware.drivers")
"""Concrete device implementations: the shell builds them from a config; only hardware itself, the shell
and the stack's simulator tools (:data:`SIM_TOOLS`) import them."""
SIM_TOOLS = ("dexmove.synthesis", "dexmove.recording.sim_demos")
"""Stack modules that exist to run the simulator: trajectory synthesis (paper Sec. 3.1 is MuJoCo-based by
design) and the simulated demonstration recorder. Add a module here only if the same holds for it."""
RUN_TIME_FORBIDDEN = (*CONCRETE_DEVICES, *SIM_TOOLS)
"""What a skill or a task must never reach, directly or through anything it imports."""
HARDWARE_API = (
    "hardware.interfaces",
    "hardware.types",
    "hardware.geometry",
    "hardware.errors",
    "hardware.allegro",
    "hardware.tactile_layout",
    "hardware.control",
    "hardware.scene",
    "hardware.rig",  # the Rig container skills and tasks receive; it holds interfaces only (checked below)
)
"""What skills and tasks may use from hardware (and the ``hardware`` package root, which re-exports
errors and geometry)."""
THIRD_PARTY_NOT_FOR_SKILLS = ("mujoco",)
"""Skills and tasks need no simulator library of their own: the hand model wraps MuJoCo's kinematics."""


@dataclass(frozen=True)
class Import:
    module: str  # absolute, resolved
    line: int
    in_function: bool = False


def _under(name: str, prefixes: tuple[str, ...] | str) -> bool:
    prefixes = (prefixes,) if isinstance(prefixes, str) else prefixes
    return any(name == p or name.startswith(p + ".") for p in prefixes)


def layer_of(name: str) -> int | None:
    top = name.split(".", 1)[0]
    return LAYERS.index(top) if top in LAYERS else None


def module_name(path: Path, root: Path = ROOT) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _is_module(name: str, root: Path) -> bool:
    base = root.joinpath(*name.split("."))
    return base.with_suffix(".py").is_file() or (base / "__init__.py").is_file() or base.is_dir()


def _walk(tree: ast.AST) -> Iterator[tuple[ast.AST, bool]]:
    """Every node with whether it sits inside a function (or lambda)."""
    stack: list[tuple[ast.AST, bool]] = [(tree, False)]
    while stack:
        node, inside = stack.pop()
        yield node, inside
        deeper = inside or isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda)
        stack.extend((child, deeper) for child in ast.iter_child_nodes(node))


def imports_of(source: str, name: str, is_package: bool, root: Path = ROOT) -> list[Import]:
    """Absolute names of everything ``source`` (the module ``name``) imports."""
    package = name if is_package else name.rpartition(".")[0]
    found: list[Import] = []
    for node, inside in _walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [Import(alias.name, node.lineno, inside) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base_parts = package.split(".")
                keep = len(base_parts) - (node.level - 1)
                if keep <= 0:
                    raise AssertionError(f"{name}:{node.lineno}: relative import goes above the top package")
                base = ".".join(base_parts[:keep])
                target = f"{base}.{node.module}" if node.module else base
            else:
                target = node.module or ""
            found.append(Import(target, node.lineno, inside))
            for alias in node.names:  # `from hardware import sim` imports the submodule hardware.sim
                sub = f"{target}.{alias.name}"
                if alias.name != "*" and _is_module(sub, root):
                    found.append(Import(sub, node.lineno, inside))
        elif isinstance(node, ast.Call):  # importlib.import_module("x.y") / __import__("x.y")
            func = node.func
            fname = func.attr if isinstance(func, ast.Attribute) else func.id if isinstance(func, ast.Name) else ""
            if fname in ("import_module", "__import__") and node.args:
                arg = node.args[0]
                if isinstance(arg, ast.Constant) and isinstance(arg.value, str) and not arg.value.startswith("."):
                    found.append(Import(arg.value, node.lineno, inside))
    return found


def violations(name: str, imports: list[Import]) -> list[str]:
    """Rule violations of module ``name`` importing ``imports``, one message each."""
    out: list[str] = []

    def bad(imp: Import, why: str) -> None:
        out.append(f"{name}:{imp.line} imports {imp.module}: {why}")

    own = layer_of(name)
    for imp in imports:
        target = imp.module
        if _under(target, "tests"):
            bad(imp, "library code must never import tests (fakes belong in hardware/sim)")
            continue
        theirs = layer_of(target)
        if own is None or theirs is None:  # third-party or the standard library
            if own is not None and LAYERS[own] in ("skills", "tasks") and _under(target, THIRD_PARTY_NOT_FOR_SKILLS):
                bad(imp, f"{LAYERS[own]} use the simulator library only through the hand model (dexmove.hand_model)")
            continue
        if theirs > own:
            bad(imp, f"{LAYERS[own]} sits below {LAYERS[theirs]} (order: {' <- '.join(LAYERS)})")
            continue
        if LAYERS[own] in ("skills", "tasks"):
            if _under(target, "hardware") and target != "hardware" and not _under(target, HARDWARE_API):
                bad(imp, f"{LAYERS[own]} may use only the hardware interfaces and data types {HARDWARE_API}")
            if _under(target, SIM_TOOLS):
                bad(imp, f"{LAYERS[own]} must not use the simulator tools {SIM_TOOLS}")
        if LAYERS[own] == "dexmove" and _under(target, CONCRETE_DEVICES) and not _under(name, SIM_TOOLS):
            bad(imp, f"concrete devices are built by the shell from a config; in the stack only {SIM_TOOLS} "
                     "run the simulator")
    return out


def library_modules() -> list[tuple[str, Path]]:
    mods = []
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            if "__pycache__" not in path.parts:
                mods.append((module_name(path), path))
    return mods


@cache
def import_graph() -> dict[str, list[Import]]:
    """Module name -> its imports, for every library module."""
    return {name: imports_of(path.read_text(encoding="utf-8"), name, path.name == "__init__.py")
            for name, path in library_modules()}


def _repo_module(name: str, graph: dict[str, list[Import]]) -> str | None:
    """The library module that importing ``name`` executes last (``a.b.C`` -> ``a.b``), None outside."""
    while name and name not in graph:
        name = name.rpartition(".")[0]
    return name or None


def reach(start: str, graph: dict[str, list[Import]]) -> dict[str, list[str]]:
    """Every library module that importing ``start`` can execute, with one import chain to it. Importing
    ``a.b.c`` runs the packages ``a`` and ``a.b`` first, so those count too."""
    chains: dict[str, list[str]] = {start: [start]}
    todo = [start]
    while todo:
        mod = todo.pop()
        targets = [i.module for i in graph.get(mod, [])]
        parts = mod.split(".")
        targets += [".".join(parts[:k]) for k in range(1, len(parts))]  # parent packages run first
        for t in targets:
            hit = _repo_module(t, graph)
            if hit is not None and hit not in chains:
                chains[hit] = [*chains[mod], hit]
                todo.append(hit)
    return chains


def unexplained_lazy_imports(source: str, name: str, is_package: bool) -> list[str]:
    """Imports inside functions without a comment in the statement or on the line above it."""
    lines = source.splitlines()
    out = []
    for node, inside in _walk(ast.parse(source)):
        if inside and isinstance(node, ast.Import | ast.ImportFrom):
            statement = lines[node.lineno - 1:node.end_lineno]
            above = lines[node.lineno - 2].strip() if node.lineno >= 2 else ""
            if not any("#" in line for line in statement) and not above.startswith("#"):
                out.append(f"{name}:{node.lineno}: `{statement[0].strip()}`")
    return out


def test_rig_container_depends_on_interfaces_only() -> None:
    """``hardware.rig`` is on the skills/tasks allow-list because it imports nothing concrete."""
    targets = {i.module for i in import_graph()["hardware.rig"]}
    concrete = sorted(t for t in targets if _under(t, "hardware") and not _under(t, HARDWARE_API))
    assert not concrete, f"hardware.rig imports {concrete}; skills and tasks could reach them through it"


def test_library_modules_are_found() -> None:
    names = {name for name, _ in library_modules()}
    assert {"hardware", "hardware.types", "hardware.interfaces.arm", "dexmove.nets", "skills.base",
            "tasks.executor", "dexmove_app.cli.main"} <= names


@pytest.mark.parametrize("package", PACKAGES)
def test_import_direction(package: str) -> None:
    problems = [p for name, imports in import_graph().items() if _under(name, package)
                for p in violations(name, imports)]
    assert not problems, "import-direction violations:\n  " + "\n  ".join(problems)


@pytest.mark.parametrize("package", ["skills", "tasks"])
def test_skills_and_tasks_never_reach_the_simulator(package: str) -> None:
    graph = import_graph()
    problems = []
    for name in graph:
        if _under(name, package):
            for mod, chain in reach(name, graph).items():
                if _under(mod, RUN_TIME_FORBIDDEN):
                    problems.append(" -> ".join(chain))
    assert not problems, "reaches the simulator, a driver or synthesis:\n  " + "\n  ".join(sorted(set(problems)))


@pytest.mark.parametrize("package", PACKAGES)
def test_lazy_imports_say_why(package: str) -> None:
    problems = []
    for name, path in library_modules():
        if _under(name, package):
            problems += unexplained_lazy_imports(path.read_text(encoding="utf-8"), name, path.name == "__init__.py")
    assert not problems, ("imports inside functions are only for heavy or optional dependencies, with the reason "
                          "in a comment:\n  " + "\n  ".join(problems))


# The checker itself: each rule must catch a violation, resolve relative imports, and allow the legal ones.


def _check(name: str, source: str, is_package: bool = False) -> list[str]:
    return violations(name, imports_of(source, name, is_package))


@pytest.mark.parametrize(
    ("name", "source"),
    [
        ("hardware.sim.world", "from dexmove_app.cli import main"),
        ("hardware.types", "import skills.base"),
        ("hardware.types", "from dexmove.nets import load_checkpoint"),
        ("skills.push", "from tasks import sort"),
        ("skills.push", "from dexmove_app.tui import app"),
        ("skills.push", "from hardware.sim.devices import SimArm"),
        ("skills.push", "from hardware import sim"),  # the submodule, through the package
        ("skills.push", "import importlib\nimportlib.import_module('hardware.sim.world')"),
        ("skills.push", "def f():\n    from dexmove.synthesis.ik import HandIK"),  # lazily: still a dependency
        ("skills.push", "import mujoco"),
        ("tasks.tidy", "import dexmove_app.cli.sim"),
        ("tasks.tidy", "from hardware.drivers.franka import FrankaArm"),
        ("dexmove.synthesis.sampler", "from dexmove_app.cli import sim"),
        ("dexmove.nets.tafonet", "from hardware.sim.world import SimWorld"),
        ("dexmove.nets.tafonet", "from skills import base"),
        ("dexmove.perception.cloud", "def f():\n    from hardware.sim import build_sim_rig"),
        ("hardware.geometry", "from tests.helpers import fake"),
    ],
)
def test_checker_catches_violation(name: str, source: str) -> None:
    assert _check(name, source), f"{name}: `{source}` should violate the import direction"


@pytest.mark.parametrize(
    ("name", "source"),
    [
        ("hardware.sim.world", "from ..geometry import Pose3D\nfrom . import devices"),
        ("skills.push", "from hardware.interfaces import Arm\nfrom hardware import Pose3D\nimport numpy"),
        ("skills.push", "from hardware.scene import load_scene\nfrom hardware.tactile_layout import NUM_MARKERS"),
        ("skills.push", "from hardware.rig import Rig\nfrom dexmove.hand_model import hand_clearance"),
        ("tasks.tidy", "from skills.push import Push\nfrom hardware.types import TrackerFrame"),
        ("dexmove_app.cli.sim", "from hardware.sim.world import SimWorld\nfrom tasks import tidy"),
        ("dexmove_app.rig", "from hardware.drivers import franka"),
        ("dexmove.synthesis.replay", "from hardware.sim import SimWorld"),
        ("dexmove.hand_model.kinematics", "from hardware.models.allegro_hand import add_allegro_hand"),
    ],
)
def test_checker_allows_legal_imports(name: str, source: str) -> None:
    assert _check(name, source) == []


def test_relative_imports_resolve() -> None:
    in_package = {
        i.module
        for i in imports_of("from ..geometry import Pose3D\nfrom . import arm", "hardware.interfaces", True)
    }
    assert {"hardware.geometry", "hardware.interfaces", "hardware.interfaces.arm"} <= in_package
    in_module = {
        i.module for i in imports_of("from ..geometry import Pose3D", "hardware.interfaces.arm", False)
    }
    assert in_module == {"hardware.geometry"}


def test_reach_follows_lazy_imports_and_parent_packages() -> None:
    graph = {
        "skills": [], "skills.a": [Import("dexmove.b.c", 3, in_function=True)],
        "dexmove": [], "dexmove.b": [Import("hardware.sim", 1)], "dexmove.b.c": [],
        "hardware": [], "hardware.sim": [],
    }
    chains = reach("skills.a", graph)
    assert chains["hardware.sim"] == ["skills.a", "dexmove.b.c", "dexmove.b", "hardware.sim"]


def test_lazy_import_needs_a_reason() -> None:
    source = ("def f():\n    import torch  # lazy: torch is heavy\n\ndef g():\n    # open3d is optional\n    import open3d\n\n"
              "def h():\n    import json\n\ndef k():\n    from rich.progress import (\n        Progress,  # lazy: rich\n    )\n")
    assert unexplained_lazy_imports(source, "dexmove.x", False) == ["dexmove.x:9: `import json`"]

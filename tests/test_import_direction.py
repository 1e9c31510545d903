"""Imports point one way: hardware <- DexMove stack <- skills <- tasks <- CLI/TUI.

Every module under hardware/, dexmove_app/, skills/ and tasks/ is parsed with :mod:`ast` (nothing is
imported), its imports are resolved to absolute module names (relative imports, ``from pkg import
submodule``, ``importlib.import_module("...")`` with a literal name) and checked against the rules below.
Type-checking-only imports count too: they are dependencies all the same.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("hardware", "dexmove_app", "skills", "tasks")

SHELL = ("dexmove_app.cli", "dexmove_app.tui")
"""The application shell: may import anything."""
RIG_BUILDERS = ("dexmove_app.rig", "dexmove_app.config")
"""Modules (prefixes: ``rig*``, ``config*``) that build concrete devices from a config."""
SIM_TOOLS = ("dexmove_app.diagnostics", "dexmove_app.benchmarks", "dexmove_app.synthesis", "dexmove_app.recording",
             "dexmove_app.simtools")
"""Application-layer simulator tools behind ``dexmove sim check`` and ``dexmove bench sim``, trajectory synthesis (paper Sec. 3.1
is MuJoCo-based by design) and the simulated demonstration recorder: they exist to exercise or
harvest the simulator, so they may import it. Add a module here only if the same holds for it."""
CONCRETE_DEVICES = ("hardware.sim", "hardware.drivers")
"""Concrete device implementations; only hardware itself, the shell, the rig builders and the simulator
tools import them."""
HARDWARE_API = (
    "hardware.interfaces",
    "hardware.types",
    "hardware.geometry",
    "hardware.errors",
    "hardware.allegro",
    "hardware.tactile_layout",
    "hardware.scene",
    "hardware.rig",  # the Rig container skills and tasks receive; it holds interfaces only (checked below)
)
"""What skills and tasks may use from hardware (and the ``hardware`` package root, which re-exports
errors and geometry)."""


@dataclass(frozen=True)
class Import:
    module: str  # absolute, resolved
    line: int


def _under(name: str, prefixes: tuple[str, ...] | str) -> bool:
    prefixes = (prefixes,) if isinstance(prefixes, str) else prefixes
    return any(name == p or name.startswith(p + ".") for p in prefixes)


def _startswith_any(name: str, prefixes: tuple[str, ...]) -> bool:
    """Prefix match on the name itself (``dexmove_app.rig`` matches ``dexmove_app.rigs.franka``)."""
    return any(name.startswith(p) for p in prefixes)


def module_name(path: Path, root: Path = ROOT) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _is_module(name: str, root: Path) -> bool:
    base = root.joinpath(*name.split("."))
    return base.with_suffix(".py").is_file() or (base / "__init__.py").is_file() or base.is_dir()


def imports_of(source: str, name: str, is_package: bool, root: Path = ROOT) -> list[Import]:
    """Absolute names of everything ``source`` (the module ``name``) imports."""
    package = name if is_package else name.rpartition(".")[0]
    found: list[Import] = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [Import(alias.name, node.lineno) for alias in node.names]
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
            found.append(Import(target, node.lineno))
            for alias in node.names:  # `from hardware import sim` imports the submodule hardware.sim
                sub = f"{target}.{alias.name}"
                if alias.name != "*" and _is_module(sub, root):
                    found.append(Import(sub, node.lineno))
        elif isinstance(node, ast.Call):  # importlib.import_module("x.y") / __import__("x.y")
            func = node.func
            fname = (
                func.attr
                if isinstance(func, ast.Attribute)
                else func.id
                if isinstance(func, ast.Name)
                else ""
            )
            if fname in ("import_module", "__import__") and node.args:
                arg = node.args[0]
                if (
                    isinstance(arg, ast.Constant)
                    and isinstance(arg.value, str)
                    and not arg.value.startswith(".")
                ):
                    found.append(Import(arg.value, node.lineno))
    return found


def violations(name: str, imports: list[Import]) -> list[str]:
    """Rule violations of module ``name`` importing ``imports``, one message each."""
    out: list[str] = []

    def bad(imp: Import, why: str) -> None:
        out.append(f"{name}:{imp.line} imports {imp.module}: {why}")

    for imp in imports:
        target = imp.module
        if _under(target, "tests"):
            bad(imp, "library code must never import tests (fakes belong in hardware/sim)")
        if _under(name, "hardware"):
            if _under(target, ("dexmove_app", "skills", "tasks")):
                bad(imp, "hardware is the bottom layer and imports none of dexmove_app, skills, tasks")
            continue
        if _under(name, "skills") or _under(name, "tasks"):
            layer = "skills" if _under(name, "skills") else "tasks"
            if layer == "skills" and _under(target, "tasks"):
                bad(imp, "skills must not import tasks (tasks compose skills)")
            if _under(target, SHELL):
                bad(imp, f"{layer} must not import the CLI/TUI")
            if _under(target, "hardware") and target != "hardware" and not _under(target, HARDWARE_API):
                bad(imp, f"{layer} may use only the hardware interfaces and data types {HARDWARE_API}")
            continue
        if _under(name, "dexmove_app"):
            if _under(name, SHELL):
                continue
            if (
                _under(target, CONCRETE_DEVICES)
                and not _startswith_any(name, RIG_BUILDERS)
                and not _under(name, SIM_TOOLS)
            ):
                bad(
                    imp,
                    "concrete devices are built only by dexmove_app/rig*, dexmove_app/config* and the CLI/TUI",
                )
            if not _startswith_any(name, RIG_BUILDERS) and _under(target, ("skills", "tasks", *SHELL)):
                bad(imp, "the DexMove stack sits below skills, tasks and the CLI/TUI")
    return out


def library_modules() -> list[tuple[str, Path]]:
    mods = []
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            if "__pycache__" not in path.parts:
                mods.append((module_name(path), path))
    return mods


def test_rig_container_depends_on_interfaces_only() -> None:
    """``hardware.rig`` is on the skills/tasks allow-list because it imports nothing concrete."""
    path = ROOT / "hardware" / "rig.py"
    if not path.exists():
        pytest.skip("hardware/rig.py does not exist")
    targets = {i.module for i in imports_of(path.read_text(encoding="utf-8"), "hardware.rig", False)}
    concrete = sorted(t for t in targets if _under(t, "hardware") and not _under(t, HARDWARE_API))
    assert not concrete, f"hardware.rig imports {concrete}; skills and tasks could reach them through it"


def test_library_modules_are_found() -> None:
    names = {name for name, _ in library_modules()}
    assert {"hardware", "hardware.types", "hardware.interfaces.arm", "dexmove_app.cli.main"} <= names


@pytest.mark.parametrize("package", PACKAGES)
def test_import_direction(package: str) -> None:
    problems: list[str] = []
    for name, path in library_modules():
        if _under(name, package):
            imports = imports_of(path.read_text(encoding="utf-8"), name, path.name == "__init__.py")
            problems += violations(name, imports)
    assert not problems, "import-direction violations:\n  " + "\n  ".join(problems)


# The checker itself: each rule must catch a violation, resolve relative imports, and allow the legal ones.


def _check(name: str, source: str, is_package: bool = False) -> list[str]:
    return violations(name, imports_of(source, name, is_package))


@pytest.mark.parametrize(
    ("name", "source"),
    [
        ("hardware.sim.world", "from dexmove_app.cli import main"),
        ("hardware.types", "import skills.base"),
        ("skills.push", "from tasks import sort"),
        ("skills.push", "from dexmove_app.tui import app"),
        ("skills.push", "from hardware.sim.devices import SimArm"),
        ("skills.push", "from hardware import sim"),  # the submodule, through the package
        ("skills.push", "import importlib\nimportlib.import_module('hardware.sim.world')"),
        ("tasks.tidy", "import dexmove_app.cli.sim"),
        ("tasks.tidy", "from hardware.drivers.franka import FrankaArm"),
        ("dexmove_app.synthesis.sampler", "from ..cli import sim"),  # relative: dexmove_app.cli.sim
        ("dexmove_app.nets.tafonet", "from hardware.sim.world import SimWorld"),
        ("dexmove_app.nets.tafonet", "from skills import base"),
        ("hardware.geometry", "from tests.helpers import fake"),
    ],
)
def test_checker_catches_violation(name: str, source: str) -> None:
    assert _check(name, source), f"{name}: `{source}` should violate the import direction"


@pytest.mark.parametrize(
    ("name", "source"),
    [
        ("hardware.sim.world", "from ..geometry import Pose3D\nfrom . import hand"),
        ("skills.push", "from hardware.interfaces import Arm\nfrom hardware import Pose3D\nimport numpy"),
        (
            "skills.push",
            "from hardware.scene import load_scene\nfrom hardware.tactile_layout import NUM_MARKERS",
        ),
        ("skills.push", "from hardware.rig import Rig"),
        ("tasks.tidy", "from skills.push import Push\nfrom hardware.types import TrackerFrame"),
        ("dexmove_app.cli.sim", "from hardware.sim.world import SimWorld\nfrom tasks import tidy"),
        ("dexmove_app.rig", "from hardware.sim.devices import SimArm"),
        ("dexmove_app.config", "from hardware.drivers import franka"),
        ("dexmove_app.diagnostics", "from hardware.sim import SimWorld"),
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

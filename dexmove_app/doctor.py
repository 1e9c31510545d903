"""Environment report behind ``dexmove doctor``: what is installed and what works on this machine.

:func:`collect_report` returns a JSON-ready dict with these keys:

``dexmove``
    DexMove's version.
``python``
    ``{"version", "executable", "platform"}``.
``packages``
    One entry per required package (numpy, mujoco, torch, ...):
    ``{"import": module, "available": bool, "version": str | None, "error": str | None}``.
    A package counts as available when it actually imports here.
``torch``
    ``{"cuda_available": bool, "cuda_version": str | None, "device_count": int, "devices": [str]}``.
``rendering``
    MuJoCo offscreen rendering: ``{"backends": {"egl": probe, "osmesa": probe}, "selected": str | None,
    "source": "MUJOCO_GL" | "probe" | None}``. Each backend is probed in a fresh subprocess with
    ``MUJOCO_GL=<backend>`` (import mujoco, create a 64x64 ``mujoco.GLContext``, make it current);
    ``probe`` is ``{"ok": bool, "renderer": str | None, "error": str | None, "seconds": float}``.
    ``selected`` is what DexMove will use: ``$MUJOCO_GL`` when set, else the first working of
    egl, osmesa.
``display``
    ``{"available": bool, "DISPLAY": str | None, "WAYLAND_DISPLAY": str | None}``: whether the
    interactive MuJoCo viewer can open a window.
``optional``
    Optional hardware, scaling and export libraries (pyrealsense2, franky, can, cv2.aruco, ray, pyarrow):
    ``{"purpose", "available", "version", "install"}``; ``install`` is the hint for a missing one.
``plugins``
    Installed skill and goal-parser plugins (entry points ``dexmove.skills`` / ``dexmove.parsers``), each
    imported now: ``{"skills": {name: {"ok": bool, "problem": str | None}}, "parsers": {...}}``. A broken
    plugin is reported here (it spares the others) and does not make ``ok`` False.
``missing_required`` / ``ok``
    Names of required packages that do not import; ``ok`` is True when there are none.

Nothing heavy is imported at module level, so this module works even where a required package is
broken: ``python -m dexmove_app.doctor`` prints the report as JSON without the CLI.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import json
import os
import platform
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

from hardware.optional import install_hint

from . import __version__

__all__ = [
    "OPTIONAL_LIBRARIES",
    "RENDER_BACKENDS",
    "REQUIRED_PACKAGES",
    "collect_report",
    "probe_render_backend",
    "select_render_backend",
]

RENDER_BACKENDS: tuple[str, ...] = ("egl", "osmesa")
"""Offscreen MuJoCo backends DexMove can use, in order of preference."""

PROBE_TIMEOUT_S = 30.0
"""Longest a rendering probe may take before the backend counts as not working."""

HARDWARE_HINT = install_hint("pyrealsense2")
SCALE_HINT = install_hint("ray")


@dataclass(frozen=True)
class PackageSpec:
    """A package DexMove needs: shown ``name``, ``module`` to import, distributions to read versions from."""

    name: str
    module: str
    dists: tuple[str, ...]


REQUIRED_PACKAGES: tuple[PackageSpec, ...] = (
    PackageSpec("dexmove", "dexmove_app", ("dexmove",)),
    PackageSpec("numpy", "numpy", ("numpy",)),
    PackageSpec("mujoco", "mujoco", ("mujoco",)),
    PackageSpec("torch", "torch", ("torch",)),
    PackageSpec("open3d", "open3d", ("open3d", "open3d-cpu")),
    PackageSpec(
        "opencv",
        "cv2",
        (
            "opencv-python-headless",
            "opencv-python",
            "opencv-contrib-python-headless",
            "opencv-contrib-python",
        ),
    ),
    PackageSpec("pydantic", "pydantic", ("pydantic",)),
    PackageSpec("typer", "typer", ("typer",)),
    PackageSpec("textual", "textual", ("textual",)),
    PackageSpec("python-can", "can", ("python-can",)),
    PackageSpec("transformers", "transformers", ("transformers",)),
)


@dataclass(frozen=True)
class OptionalSpec:
    """An optional library: what it is for and how to install it."""

    name: str
    module: str
    dists: tuple[str, ...]
    purpose: str
    install: str


OPTIONAL_LIBRARIES: tuple[OptionalSpec, ...] = (
    OptionalSpec(
        "pyrealsense2", "pyrealsense2", ("pyrealsense2",), "RealSense D435i depth cameras", HARDWARE_HINT
    ),
    OptionalSpec("franky", "franky", ("franky-control",), "Franka FR3 arm control", HARDWARE_HINT),
    # python-can and OpenCV are core dependencies; the hint reinstalls them if they are broken.
    OptionalSpec(
        "can", "can", ("python-can",), "Allegro hand over CAN (python-can)", "pip install 'python-can>=4.3'"
    ),
    OptionalSpec(
        "cv2.aruco",
        "cv2.aruco",
        ("opencv-python-headless", "opencv-python"),
        "ArUco object tracking",
        "pip install 'opencv-python-headless>=4.9'",
    ),
    OptionalSpec("ray", "ray", ("ray",), "parallel workers", SCALE_HINT),
    OptionalSpec("pyarrow", "pyarrow", ("pyarrow",), "LeRobot dataset export", install_hint("pyarrow")),
)

_PROBE_SCRIPT = """
import sys
import mujoco
ctx = mujoco.GLContext(64, 64)
ctx.make_current()
from OpenGL import GL
renderer = (GL.glGetString(GL.GL_RENDERER) or b"").decode(errors="replace")
ctx.free()
if not renderer:  # e.g. GLFW without a display only warns; no context was made current
    sys.exit("no current OpenGL context (GL_RENDERER is empty)")
print("RENDERER=" + renderer)
"""
"""Run with ``MUJOCO_GL=<backend>``: make a context current and read the renderer; nothing is drawn."""


def _short_error(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}".splitlines()[0][:300]


def _dist_version(dists: tuple[str, ...]) -> str | None:
    for dist in dists:
        try:
            return importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            continue
    return None


def _import_status(module: str, dists: tuple[str, ...]) -> dict[str, Any]:
    """Import ``module`` here; report whether that worked and the version."""
    try:
        mod = importlib.import_module(module)
    except Exception as exc:  # ImportError, or a broken native library raising anything else
        return {
            "import": module,
            "available": False,
            "version": _dist_version(dists),
            "error": _short_error(exc),
        }
    version = getattr(mod, "__version__", None)
    if not isinstance(version, str):
        version = _dist_version(dists)
    return {"import": module, "available": True, "version": version, "error": None}


def _torch_report(torch_ok: bool) -> dict[str, Any]:
    report: dict[str, Any] = {"cuda_available": False, "cuda_version": None, "device_count": 0, "devices": []}
    if not torch_ok:
        return report
    import torch  # lazy: torch loads only with a network

    report["cuda_version"] = torch.version.cuda
    try:
        if torch.cuda.is_available():
            n = torch.cuda.device_count()
            report.update(
                cuda_available=True, device_count=n, devices=[torch.cuda.get_device_name(i) for i in range(n)]
            )
    except Exception as exc:  # a broken driver: report, don't crash the doctor
        report["error"] = _short_error(exc)
    return report


def probe_render_backend(backend: str, timeout_s: float = PROBE_TIMEOUT_S) -> dict[str, Any]:
    """Try MuJoCo offscreen rendering with ``MUJOCO_GL=backend`` in a fresh Python subprocess.

    Returns ``{"ok", "renderer", "error", "seconds"}``; ``renderer`` is the OpenGL renderer string
    (e.g. ``llvmpipe`` for software rendering). The backend works when a context could be made
    current and reports a renderer.
    """
    env = dict(os.environ, MUJOCO_GL=backend)
    if backend in RENDER_BACKENDS:
        env["PYOPENGL_PLATFORM"] = backend  # must agree with MUJOCO_GL, whatever the caller had set
    t0 = time.monotonic()
    try:
        proc = subprocess.run(
            [sys.executable, "-c", _PROBE_SCRIPT], env=env, capture_output=True, text=True, timeout=timeout_s
        )
    except subprocess.TimeoutExpired:
        return {
            "ok": False,
            "renderer": None,
            "error": f"timed out after {timeout_s:.0f} s",
            "seconds": round(time.monotonic() - t0, 2),
        }
    seconds = round(time.monotonic() - t0, 2)
    if proc.returncode != 0:
        lines = [ln.strip() for ln in proc.stderr.splitlines() if ln.strip()]
        error = lines[-1][:300] if lines else f"exit code {proc.returncode}"
        return {"ok": False, "renderer": None, "error": error, "seconds": seconds}
    renderer = next(
        (ln[len("RENDERER=") :] for ln in proc.stdout.splitlines() if ln.startswith("RENDERER=")), ""
    )
    return {"ok": True, "renderer": renderer or None, "error": None, "seconds": seconds}


def select_render_backend(
    probes: dict[str, dict[str, Any]], env: dict[str, str] | None = None
) -> tuple[str | None, str | None]:
    """(backend, source): ``$MUJOCO_GL`` if set, else the first working of :data:`RENDER_BACKENDS`."""
    env = os.environ if env is None else env
    chosen = env.get("MUJOCO_GL", "").strip().lower()
    if chosen:
        return chosen, "MUJOCO_GL"
    for backend in RENDER_BACKENDS:
        if probes.get(backend, {}).get("ok"):
            return backend, "probe"
    return None, None


def _rendering_report() -> dict[str, Any]:
    backends = list(RENDER_BACKENDS)
    env_choice = os.environ.get("MUJOCO_GL", "").strip().lower()
    if env_choice and env_choice not in backends:
        backends.append(env_choice)  # say whether the user's own choice works too
    with ThreadPoolExecutor(max_workers=len(backends)) as pool:
        probes = dict(zip(backends, pool.map(probe_render_backend, backends), strict=True))
    selected, source = select_render_backend(probes)
    return {"backends": probes, "selected": selected, "source": source}


def _display_report() -> dict[str, Any]:
    display = os.environ.get("DISPLAY") or None
    wayland = os.environ.get("WAYLAND_DISPLAY") or None
    return {"available": bool(display or wayland), "DISPLAY": display, "WAYLAND_DISPLAY": wayland}


def _optional_report() -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {}
    for spec in OPTIONAL_LIBRARIES:
        status = _import_status(spec.module, spec.dists)
        out[spec.name] = {
            "purpose": spec.purpose,
            "available": status["available"],
            "version": status["version"] if status["available"] else None,
            "install": None if status["available"] else spec.install,
        }
    return out


def _plugins_report() -> dict[str, dict[str, dict[str, Any]]]:
    """Every installed plugin, imported: whether it can be used and, if not, why."""
    from skills.base import load_skill_plugins  # lazy: plugins import their own dependencies
    from skills.plugins import (  # lazy: the skills package loads its built-ins; only this report needs it
        PARSER_GROUP,
        SKILL_GROUP,
        entry_point_names,
    )
    from tasks.parsing.base import load_parser_plugins  # lazy: the task layer takes about 1 s to import

    out: dict[str, dict[str, dict[str, Any]]] = {}
    for kind, group, load in (("skills", SKILL_GROUP, load_skill_plugins), ("parsers", PARSER_GROUP, load_parser_plugins)):
        problems = load()
        out[kind] = {n: {"ok": n not in problems, "problem": problems.get(n)} for n in entry_point_names(group)}
    return out


def collect_report() -> dict[str, Any]:
    """Inspect this machine; see the module docstring for the keys. Takes a few seconds (imports, probes)."""
    # The rendering probes run in subprocesses; start them first so they overlap with the imports.
    with ThreadPoolExecutor(max_workers=1) as pool:
        rendering_future = pool.submit(_rendering_report)
        packages = {spec.name: _import_status(spec.module, spec.dists) for spec in REQUIRED_PACKAGES}
        packages["dexmove"]["version"] = __version__
        torch_report = _torch_report(packages["torch"]["available"])
        optional = _optional_report()
        rendering = rendering_future.result()
    missing = [name for name, status in packages.items() if not status["available"]]
    return {
        "dexmove": __version__,
        "python": {
            "version": platform.python_version(),
            "executable": sys.executable,
            "platform": platform.platform(),
        },
        "packages": packages,
        "torch": torch_report,
        "rendering": rendering,
        "display": _display_report(),
        "optional": optional,
        "plugins": _plugins_report(),
        "missing_required": missing,
        "ok": not missing,
    }


if __name__ == "__main__":
    report = collect_report()
    print(json.dumps(report, indent=2))
    sys.exit(0 if report["ok"] else 1)

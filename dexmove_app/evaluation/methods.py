"""The evaluation's method registry: ``--method NAME`` -> (skill name, skill options).

A method is a registered skill with fixed options (an ablation is the same skill with a switch turned
off). The registry holds names and options only - plain data - so the evaluation core does not import
the skill layer; the caller's :class:`~dexmove_app.evaluation.runner.SkillBackend` instantiates them.

Register a method with :func:`register_method`::

    register_method("single_contact_push", skill="single_contact_push", module="skills.single_contact_push",
                    description="one fingertip pushing with a planner (stands in for CORN / DyWA)")
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from hardware.errors import RegistryError

__all__ = ["MethodSpec", "available_methods", "get_method", "register_method"]


@dataclass(frozen=True)
class MethodSpec:
    """What ``--method name`` runs: the skill registered as ``skill`` (in module ``module``) with ``options``."""

    name: str
    skill: str
    module: str
    """The module that registers the skill (imported by the backend before the skill is looked up)."""
    options: dict[str, Any] = field(default_factory=dict)
    description: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "skill": self.skill, "module": self.module, "options": dict(self.options),
                "description": self.description}


_METHODS: dict[str, MethodSpec] = {}


def register_method(name: str, skill: str, module: str, options: dict[str, Any] | None = None,
                    description: str = "", replace: bool = False) -> MethodSpec:
    """Register ``name``; RegistryError if it exists with a different definition (unless ``replace``)."""
    spec = MethodSpec(name, skill, module, dict(options or {}), description)
    old = _METHODS.get(name)
    if old is not None and old != spec and not replace:
        raise RegistryError(f"evaluation method {name!r} is already registered (skill {old.skill!r}, "
                            f"options {old.options}); pass replace=True to redefine it")
    _METHODS[name] = spec
    return spec


def get_method(name: str) -> MethodSpec:
    """The method ``name``; RegistryError listing the registered ones otherwise."""
    try:
        return _METHODS[name]
    except KeyError:
        raise RegistryError(f"unknown evaluation method {name!r}; registered methods: {available_methods()}") from None


def available_methods() -> list[str]:
    return sorted(_METHODS)


register_method(
    "single_contact_push", skill="single_contact_push", module="skills.single_contact_push",
    description="one fingertip pushing with a stroke planner, closed loop on the tracked pose (stands in for "
                "the paper's single-contact gripper baselines CORN and DyWA)")

# The DexMove skill and its ablations (paper Sec. 5.1-5.2): one skill, planners chosen by ``method``
# (skills/dexmove/methods.py holds what each one loads).
for _name, _desc in (
    ("dexmove", "contact policy + TaFo-Net + DexMove-Policy in a 30 Hz closed loop (paper Sec. 4)"),
    ("heuristic_force", "DexMove with TaFo-Net replaced by the slip rule: raise the force by a fixed increment"),
    ("no_cross_finger", "DexMove with a TaFo-Net trained without cross-finger attention"),
    ("no_shear", "DexMove with a TaFo-Net trained on the normal channel only"),
    ("wrist_only", "a policy trained on wrist-only data; finger joints locked after contact"),
    ("open_loop", "replays the nearest previously successful trajectory of the library without feedback"),
    ("replan", "contact policy + TaFo-Net + the synthesis planner (eq. 3-8) re-run on the measured state "
               "every chunk instead of DexMove-Policy: the model-based expert of `dexmove record rollouts`"),
    ("replan_wrist_only", "replan with the finger joints locked at the contact posture (the wrist-only "
                          "ablation's expert)"),
    ("dagger", "DexMove with the replan expert's plan attached to every chunk (DAgger collection, "
               "`dexmove record rollouts --method dagger`; option expert_share executes the expert's)"),
    ("dagger_wrist_only", "the wrist-only ablation with the replan_wrist_only expert labelling (DAgger)"),
):
    register_method(_name, skill="move_object_to_pose", module="skills.dexmove",
                    options={"method": _name}, description=_desc)

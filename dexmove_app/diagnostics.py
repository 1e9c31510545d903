"""``dexmove sim check``: build the world, run physics with the hand still, report what is wrong."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from hardware.scene.schema import Scene

MAX_PENETRATION_M = 0.002
MAX_SETTLE_DRIFT_M = 0.005


@dataclass
class CheckReport:
    scene: str
    seconds: float
    physics_steps: int
    timestep_ms: float
    n_bodies: int
    n_geoms: int
    n_contact_pairs: int
    contacts_at_end: int
    contact_summary: dict[str, int] = field(default_factory=dict)
    max_penetration_m: float = 0.0
    max_penetration_pair: str = ""
    nan_detected: bool = False
    self_collisions: list[str] = field(default_factory=list)
    object_drift_m: dict[str, float] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)

    @property
    def sound(self) -> bool:
        return not self.problems

    def to_dict(self) -> dict:
        d = asdict(self)
        d["sound"] = self.sound
        return d


def _pair_kind(world, g: int) -> str:
    if world.is_hand_geom[g]:
        return "hand"
    k = int(world.geom_object_index[g])
    if k:
        return world.object_names[k - 1]
    return "table"


def check_world(scene: Scene, seconds: float = 1.0, seed: int = 0) -> CheckReport:
    """Build the world for ``scene``, run ``seconds`` of physics with the hand still, and report."""
    from hardware.sim import SimWorld  # lazy: the simulator loads only when something is simulated

    world = SimWorld(scene, seed=seed)
    start = {n: p.position.copy() for n, p in world.object_poses().items()}
    n_steps = int(round(seconds / world.timestep_s))
    nan = False
    worst, worst_pair = 0.0, ""
    for _ in range(max(1, n_steps // world.config.substeps)):
        world.step_control()
        if world.has_nan():
            nan = True
            break
        pen, pair = world.max_penetration()
        if pen > worst:
            worst, worst_pair = pen, pair
    summary: dict[str, int] = {}
    for c in world.contacts():
        a, b = sorted((_pair_kind(world, c.geom1), _pair_kind(world, c.geom2)))
        summary[f"{a} / {b}"] = summary.get(f"{a} / {b}", 0) + 1
    m = world.model
    report = CheckReport(
        scene=scene.name, seconds=world.time, physics_steps=int(round(world.time / world.timestep_s)),
        timestep_ms=world.timestep_s * 1e3, n_bodies=int(m.nbody), n_geoms=int(m.ngeom), n_contact_pairs=int(m.npair),
        contacts_at_end=int(world.data.ncon), contact_summary=summary, max_penetration_m=float(worst),
        max_penetration_pair=worst_pair, nan_detected=nan,
        self_collisions=[f"{a} / {b} ({p * 1e3:.2f} mm)" for a, b, p in world.self_collisions()],
    )
    if nan:
        report.problems.append(f"NaN in the simulation state at t = {world.time:.3f} s")
        return report
    for n, p in world.object_poses().items():
        drift = float(np.linalg.norm(p.position - start[n]))
        report.object_drift_m[n] = drift
        if drift > MAX_SETTLE_DRIFT_M:
            report.problems.append(
                f"object {n!r} moved {drift * 1e3:.1f} mm while nothing touched it (limit {MAX_SETTLE_DRIFT_M * 1e3:.0f} mm): "
                "it is unstable, falling or resting on another object"
            )
    if worst > MAX_PENETRATION_M:
        report.problems.append(
            f"penetration {worst * 1e3:.1f} mm between {worst_pair} (limit {MAX_PENETRATION_M * 1e3:.0f} mm)"
        )
    if report.self_collisions:
        report.problems.append(f"hand self-collision at rest: {', '.join(report.self_collisions)}")
    hand_contacts = [k for k in summary if "hand" in k]
    if hand_contacts:
        report.problems.append(f"the resting hand touches something: {', '.join(hand_contacts)}")
    return report

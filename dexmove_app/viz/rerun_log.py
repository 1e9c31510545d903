"""A rerun recording (``.rrd``) of a run, on the simulation clock, for replay in the rerun viewer.

:class:`RerunLog` is a :class:`~.observe.RunObserver`. Everything is logged on the timeline ``sim``
(seconds of the rig's clock: simulated time in sim) under ``prefix`` (``""`` for one run, one subtree per
trial in an evaluation):

=========================================  ===========================================================
entity                                     what
=========================================  ===========================================================
``world``                                  table frame, z up (m)
``world/table/*``                          the table top tiles and legs (static)
``world/regions/<name>``                   the scene's regions, outlined on the table (static)
``world/objects/<name>``                   each object's true pose (sim) at ``scene_hz``; its geoms below
``world/hand/{boxes,capsules,cylinders}``  the hand's links (sim) at ``scene_hz``
``world/targets/<name>``                   each target: the object's outline at its target pose
``world/cloud/<name>``                     the object point cloud D the contact policy saw
``world/chunk``                            the predicted wrist path of each action chunk (T_f points)
``world/wrist``                            the measured wrist position (every step)
``tactile/<finger>/{image,shear}``         the field V per finger at ``tactile_hz``: the normal channel as
                                           a 32 x 32 image of the cap seen from outside (pole at the
                                           centre), and the shear of each marker as arrows
``forces/<finger>/{measured,planned}``     G per finger (mm): measured indentation and the chunk's plan
``phase``, ``log``                         phase changes; task steps, results, infos and warnings
=========================================  ===========================================================

The 3D scene comes from the simulated world (``world``); on the real robot (no world) the objects are the
tracked pose of the object being moved and the hand is its measured wrist position.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco
import numpy as np
import rerun as rr
from scipy.spatial.transform import Rotation

from hardware.allegro import FINGERS
from hardware.errors import ConfigError, RegistryError
from hardware.scene import Scene
from hardware.sim import SimWorld
from hardware.sim.config import object_body_name
from hardware.tactile_layout import NUM_MARKERS, marker_layout

from .observe import RunObserver, RunState

if TYPE_CHECKING:  # the logger reads events; it needs no task or skill machinery to import
    from skills import SkillEvent
    from tasks.executor import TaskEvent

__all__ = ["RerunConfig", "RerunLog", "TIMELINE", "TACTILE_IMAGE_PX", "tactile_image"]

TIMELINE = "sim"
"""The timeline every entity is logged on: seconds of the rig's clock."""
TACTILE_IMAGE_PX = 32
"""Side of the per-finger tactile image (px)."""
APPLICATION_ID = "dexmove"
TARGET_Z_M = 0.002


@dataclass(frozen=True)
class RerunConfig:
    """Rates of the recording (per second of the run's clock); the per-step scalars are always logged."""

    scene_hz: float = 15.0
    """Object and hand poses."""
    tactile_hz: float = 10.0
    """Tactile images and shear arrows."""

    def __post_init__(self) -> None:
        for name in ("scene_hz", "tactile_hz"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"rerun: {name} must be > 0, got {getattr(self, name)}")


def _disk_coords() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Marker positions on the tactile image (33, 2) px, and their (e1, e2) tangent directions there (33, 2)
    each (image axes: u right, v down). The cap is seen from outside: polar angle -> radius, azimuth -> angle."""
    lay = marker_layout()
    half = TACTILE_IMAGE_PX / 2.0
    r = lay.polar_rad / max(float(lay.polar_rad.max()), 1e-9) * (0.8 * half)
    az = lay.azimuth_rad
    uv = np.column_stack([half + r * np.cos(az), half - r * np.sin(az)])
    e1 = np.column_stack([-np.sin(az), -np.cos(az)])  # increasing azimuth (v points down)
    e2 = np.column_stack([-np.cos(az), np.sin(az)])  # towards the pole
    return uv, e1, e2


_UV, _E1, _E2 = _disk_coords()
_ys, _xs = np.mgrid[0:TACTILE_IMAGE_PX, 0:TACTILE_IMAGE_PX] + 0.5
_KERNEL = np.exp(-((_xs.ravel()[None] - _UV[:, :1]) ** 2 + (_ys.ravel()[None] - _UV[:, 1:]) ** 2) / (2 * 2.2 ** 2))
"""(33, px * px) splat of each marker on the image."""


def tactile_image(field: np.ndarray) -> np.ndarray:
    """(32, 32) uint8: the normal channel of one finger's field V (33, 4), splatted at the markers."""
    normal = np.clip(np.asarray(field, float).reshape(NUM_MARKERS, -1)[:, 3], 0.0, 1.0)
    return (255 * np.clip(normal @ _KERNEL, 0.0, 1.0)).reshape(TACTILE_IMAGE_PX, TACTILE_IMAGE_PX).astype(np.uint8)


def tactile_arrows(field: np.ndarray, length_px: float = 6.0) -> tuple[np.ndarray, np.ndarray]:
    """Origins (33, 2) and vectors (33, 2) px of the markers' shear (direction channels x magnitude)."""
    f = np.asarray(field, float).reshape(NUM_MARKERS, -1)
    vec = (f[:, 0:1] * _E1 + f[:, 1:2] * _E2) * f[:, 2:3] * length_px
    return _UV, vec


def _xyzw(quat_wxyz: np.ndarray) -> np.ndarray:
    q = np.asarray(quat_wxyz, float)
    return q[..., [1, 2, 3, 0]]


def _rgba(model: mujoco.MjModel, g: int) -> list[int]:
    return [int(round(255 * float(c))) for c in model.geom_rgba[g]]


def _geom_archetype(model: mujoco.MjModel, g: int):
    """The geom ``g`` in its own frame as a rerun archetype, or None (planes, height fields)."""
    t, size, rgba = int(model.geom_type[g]), model.geom_size[g], _rgba(model, g)
    G = mujoco.mjtGeom
    if t == G.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[size[:3]], colors=[rgba], fill_mode="solid")
    if t == G.mjGEOM_CYLINDER:
        return rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], colors=[rgba], fill_mode="solid")
    if t == G.mjGEOM_CAPSULE:
        return rr.Capsules3D(lengths=[2 * size[1]], radii=[size[0]], translations=[[0, 0, -size[1]]], colors=[rgba])
    if t in (G.mjGEOM_SPHERE, G.mjGEOM_ELLIPSOID):
        half = [size[0]] * 3 if t == G.mjGEOM_SPHERE else size[:3]
        return rr.Ellipsoids3D(half_sizes=[half], colors=[rgba], fill_mode="solid")
    if t == G.mjGEOM_MESH:
        m = int(model.geom_dataid[g])
        va, vn = int(model.mesh_vertadr[m]), int(model.mesh_vertnum[m])
        fa, fn = int(model.mesh_faceadr[m]), int(model.mesh_facenum[m])
        return rr.Mesh3D(vertex_positions=model.mesh_vert[va:va + vn], triangle_indices=model.mesh_face[fa:fa + fn],
                         albedo_factor=rgba)
    return None


def _entity(name: str) -> str:
    return rr.escape_entity_path_part(name)


class RerunLog(RunObserver):
    """Writes a run to ``path`` (see the module docstring). ``world``: the simulated world (None on hardware)."""

    def __init__(self, path: Path, scene: Scene, world: SimWorld | None = None, prefix: str = "",
                 config: RerunConfig | None = None, recording_name: str | None = None):
        self.path, self.scene, self.world = Path(path), scene, world
        self.config = config or RerunConfig()
        self.prefix = prefix.strip("/")
        if Path(path).suffix.lower() != ".rrd":
            raise ConfigError(f"rerun recording {path}: the name must end in .rrd")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.rec = rr.RecordingStream(APPLICATION_ID)
        self.rec.save(str(self.path))
        if recording_name:
            self.rec.send_recording_name(recording_name)
        self._next_scene_s = self._next_tactile_s = -np.inf
        self._logged_targets: dict[str, tuple[float, float, float]] = {}
        self._log_static()

    # ------------------------------------------------------------------ helpers
    def _p(self, path: str) -> str:
        return f"{self.prefix}/{path}" if self.prefix else path

    def _at(self, t_s: float) -> None:
        self.rec.set_time(TIMELINE, duration=float(t_s))

    def _log_static(self) -> None:
        rec = self.rec
        rec.log(self._p("world"), rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        for r in self.scene.regions:
            (cx, cy), (sx, sy) = r.center, r.size
            ring = [[cx - sx / 2, cy - sy / 2, TARGET_Z_M], [cx + sx / 2, cy - sy / 2, TARGET_Z_M],
                    [cx + sx / 2, cy + sy / 2, TARGET_Z_M], [cx - sx / 2, cy + sy / 2, TARGET_Z_M],
                    [cx - sx / 2, cy - sy / 2, TARGET_Z_M]]
            rec.log(self._p(f"world/regions/{_entity(r.name)}"),
                    rr.LineStrips3D([ring], colors=[[150, 150, 150]], labels=[r.name]), static=True)
        if self.world is None:
            sx, sy = self.scene.table.size
            rec.log(self._p("world/table/top"), rr.Boxes3D(half_sizes=[[sx / 2, sy / 2, 0.01]], centers=[[0, 0, -0.01]],
                                                          colors=[[184, 158, 128]], fill_mode="solid"), static=True)
            return
        model = self.world.model
        for g in range(model.ngeom):
            name = model.geom(g).name
            if name.startswith(("table_", "patch_", "leg_")):
                arch = _geom_archetype(model, g)
                if arch is not None:
                    ent = self._p(f"world/table/{_entity(name)}")
                    rec.log(ent, rr.Transform3D(translation=model.geom_pos[g], quaternion=_xyzw(model.geom_quat[g])),
                            static=True)
                    rec.log(ent, arch, static=True)
        self._object_bodies = {}
        for obj in self.scene.objects:
            body = int(model.body(object_body_name(obj.name)).id)
            self._object_bodies[obj.name] = body
            for g in np.flatnonzero(model.geom_bodyid == body):
                arch = _geom_archetype(model, int(g))
                if arch is None:
                    continue
                ent = self._p(f"world/objects/{_entity(obj.name)}/geom_{int(g)}")
                rec.log(ent, rr.Transform3D(translation=model.geom_pos[g], quaternion=_xyzw(model.geom_quat[g])),
                        static=True)
                rec.log(ent, arch, static=True)
        hand = np.flatnonzero(self.world.is_hand_geom)
        G = mujoco.mjtGeom
        self._hand = {kind: hand[model.geom_type[hand] == t] for kind, t in
                      (("boxes", G.mjGEOM_BOX), ("capsules", G.mjGEOM_CAPSULE), ("cylinders", G.mjGEOM_CYLINDER))}

    # ------------------------------------------------------------------ hooks
    def on_tick(self, now_s: float, state: RunState) -> None:
        if self.world is None or now_s + 1e-9 < self._next_scene_s:
            return
        self._next_scene_s = now_s + 1.0 / self.config.scene_hz
        self._at(now_s)
        d, model, rec = self.world.data, self.world.model, self.rec
        for name, body in self._object_bodies.items():
            rec.log(self._p(f"world/objects/{_entity(name)}"),
                    rr.Transform3D(translation=d.xpos[body], quaternion=_xyzw(d.xquat[body])))
        for kind, ids in self._hand.items():
            if not len(ids):
                continue
            pos = d.geom_xpos[ids]
            rot = d.geom_xmat[ids].reshape(-1, 3, 3)
            quats = Rotation.from_matrix(rot).as_quat()  # x, y, z, w
            size = model.geom_size[ids]
            colors = (255 * model.geom_rgba[ids]).round().astype(np.uint8)
            ent = self._p(f"world/hand/{kind}")
            if kind == "boxes":
                rec.log(ent, rr.Boxes3D(centers=pos, half_sizes=size[:, :3], quaternions=quats, colors=colors,
                                        fill_mode="solid"))
            elif kind == "capsules":
                base = pos - rot[:, :, 2] * size[:, 1:2]
                rec.log(ent, rr.Capsules3D(lengths=2 * size[:, 1], radii=size[:, 0], translations=base,
                                           quaternions=quats, colors=colors))
            else:
                rec.log(ent, rr.Cylinders3D(lengths=2 * size[:, 1], radii=size[:, 0], centers=pos, quaternions=quats,
                                            colors=colors, fill_mode="solid"))

    def on_task(self, e: TaskEvent, state: RunState) -> None:
        self._at(e.time_s)
        d = e.data
        if e.kind == "plan":
            for i, m in enumerate(d.get("moves", [])):
                self.rec.log(self._p("log"), rr.TextLog(f"plan {i + 1}: {m['kind']} {m['object']} -> ({m['x']:+.3f}, "
                                                        f"{m['y']:+.3f}) m, {m['yaw_deg']:+.0f} deg", level="INFO"))
        elif e.kind == "step_start":
            self.rec.log(self._p("log"), rr.TextLog(f"step {(e.step or 0) + 1}: {d['move_kind']} {d['object']} "
                                                    f"(attempt {d['attempt']})", level="INFO"))
        elif e.kind == "step_done":
            r = d["result"]
            self.rec.log(self._p("log"), rr.TextLog(f"{'ok' if r['success'] else r['status']} {r['object']}: "
                                                    f"{r['pos_err_m'] * 100:.1f} cm, {r['yaw_err_deg']:.1f} deg - "
                                                    f"{r['message']}", level="INFO" if r["success"] else "WARN"))
        elif e.kind in ("info", "replan") and (d.get("message") or d.get("drifted")):
            text = d.get("message") or f"drift: {', '.join(d['drifted'])} moved; re-planning"
            self.rec.log(self._p("log"), rr.TextLog(str(text), level="WARN"))
        self._log_targets(state)

    def on_skill(self, e: SkillEvent, state: RunState) -> None:
        self._at(e.time_s)
        d, rec = e.data, self.rec
        if e.kind == "phase":
            rec.log(self._p("phase"), rr.TextLog(f"{e.skill}: {d['phase']}", level="INFO"))
        elif e.kind in ("info", "warning"):
            if d.get("message"):
                rec.log(self._p("log"), rr.TextLog(f"{e.skill}: {d['message']}",
                                                   level="WARN" if e.kind == "warning" else "INFO"))
            if d.get("cloud") is not None:
                pts = np.asarray(d["cloud"], np.float32).reshape(-1, 3)
                rec.log(self._p(f"world/cloud/{_entity(str(d.get('object', state.active or 'object')))}"),
                        rr.Points3D(pts, radii=0.002, colors=[[80, 170, 255]]))
        elif e.kind == "step":
            self._log_step(e.time_s, d)
        elif e.kind == "done":
            res = d.get("result", {})
            rec.log(self._p("phase"), rr.TextLog(f"{e.skill}: done ({res.get('status')}) {res.get('message', '')}",
                                                 level="INFO" if res.get("success") else "WARN"))
        self._log_targets(state)

    def _log_step(self, t_s: float, d: dict) -> None:
        rec = self.rec
        for k, finger in enumerate(FINGERS):
            if "force_mm" in d:
                rec.log(self._p(f"forces/{finger}/measured"), rr.Scalars(float(d["force_mm"][k])))
            if d.get("planned_force_mm") is not None:
                rec.log(self._p(f"forces/{finger}/planned"), rr.Scalars(float(d["planned_force_mm"][k])))
        if d.get("wrist_pos") is not None:
            rec.log(self._p("world/wrist"), rr.Points3D([d["wrist_pos"]], radii=0.006, colors=[[255, 120, 40]]))
        if self.world is None and d.get("obj") is not None:
            rec.log(self._p("world/tracked"), rr.Points3D([[d["obj"][0], d["obj"][1], 0.01]], radii=0.01))
        chunk = d.get("chunk")
        if chunk is not None:
            rec.log(self._p("world/chunk"), rr.LineStrips3D([chunk["wrist_pos"]], colors=[[255, 60, 200]], radii=0.002))
            rec.log(self._p("world/chunk/points"), rr.Points3D(chunk["wrist_pos"], radii=0.004, colors=[[255, 60, 200]]))
        tactile = d.get("tactile")
        if tactile is not None and t_s + 1e-9 >= self._next_tactile_s:
            self._next_tactile_s = t_s + 1.0 / self.config.tactile_hz
            field = np.asarray(tactile, float).reshape(len(FINGERS), NUM_MARKERS, -1)
            for k, finger in enumerate(FINGERS):
                rec.log(self._p(f"tactile/{finger}/image"), rr.Image(tactile_image(field[k])))
                origins, vectors = tactile_arrows(field[k])
                rec.log(self._p(f"tactile/{finger}/shear"), rr.Arrows2D(origins=origins, vectors=vectors,
                                                                        colors=[[255, 80, 80]]))

    def _log_targets(self, state: RunState) -> None:
        for name, pose in state.targets.items():
            key = (round(pose.x, 5), round(pose.y, 5), round(pose.yaw, 5))
            if self._logged_targets.get(name) == key:
                continue
            self._logged_targets[name] = key
            try:
                outline = self.scene.object(name).footprint(pose)
            except RegistryError:  # not an object of this scene: nothing to outline
                continue
            ring = np.column_stack([np.vstack([outline, outline[:1]]), np.full(len(outline) + 1, TARGET_Z_M)])
            self.rec.log(self._p(f"world/targets/{_entity(name)}"),
                         rr.LineStrips3D([ring], colors=[[60, 220, 90]], labels=[name]))

    def close(self) -> None:
        self.rec.flush()
        self.rec.disconnect()

"""Build the MuJoCo tabletop world from a scene with ``mujoco.MjSpec``.

Element names (unique): table surface geoms ``table_<i>`` / ``patch_<name>_<i>``, object bodies
``obj_<name>`` with free joints ``obj_<name>_free`` and geoms ``obj_<name>_<k>``, the commanded wrist
``wrist_target`` (mocap), the hand (see :mod:`hardware.models.allegro_hand`) welded to it (``arm: floating``) or
on the FR3's flange through the mount ``fr3_mount`` (``arm: fr3``, see :mod:`hardware.models.fr3`), cameras by name.

**Surfaces and friction.** The table top is tiled into box geoms so that each friction patch (the
paper's Fric. B tape strips) is its own geom, flush with the top (z = 0), with no second surface under
it. Object-surface contacts are explicit contact pairs whose friction mixes the object's and the
surface's coefficients by ``table.friction_combine``; object-object and hand contacts use MuJoCo's
default (the larger coefficient).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from ..models.allegro_hand import (
    COLLIDE_HAND,
    COLLIDE_OBJECT,
    COLLIDE_SELF,
    COLLIDE_SURFACE,
    add_allegro_hand,
)
from ..models.fr3 import build_fr3
from ..scene.schema import combine_friction
from .config import CameraSpec, WorldConfig, default_cameras, object_body_name
from .markers import add_marker_plates

if TYPE_CHECKING:
    from ..scene import Scene

DEFAULT_OBJECT_FRICTION = 0.5
TABLE_RGBA = (0.72, 0.62, 0.50, 1.0)
PATCH_RGBA = (0.95, 0.80, 0.25, 1.0)
FLOOR_HALF_SIZE_M = 30.0
"""Half the side of the floor plane as drawn (m; a plane collides everywhere whatever its size). The side
cameras look out almost to the horizon - their top rows reach the floor about 20 m away - and a shorter
floor left a black band of empty space across the top of their images."""


@dataclass(frozen=True)
class SurfaceTile:
    """One rectangle of the table top (m, table frame) and its friction."""

    name: str
    lower: tuple[float, float]
    upper: tuple[float, float]
    friction: float
    is_patch: bool


def tile_table(scene: Scene) -> list[SurfaceTile]:
    """Split the table top into rectangles: every patch cell is a tile, the rest of the table is
    merged row-wise. Later patches win where patches overlap."""
    sx, sy = scene.table.size
    xs = {-sx / 2, sx / 2}
    ys = {-sy / 2, sy / 2}
    for p in scene.table.patches:
        for v, lim in ((p.center[0] - p.size[0] / 2, sx / 2), (p.center[0] + p.size[0] / 2, sx / 2)):
            xs.add(float(np.clip(v, -lim, lim)))
        for v, lim in ((p.center[1] - p.size[1] / 2, sy / 2), (p.center[1] + p.size[1] / 2, sy / 2)):
            ys.add(float(np.clip(v, -lim, lim)))
    xs_s, ys_s = sorted(xs), sorted(ys)
    tiles: list[SurfaceTile] = []
    n = 0
    for j in range(len(ys_s) - 1):
        y0, y1 = ys_s[j], ys_s[j + 1]
        if y1 - y0 < 1e-9:
            continue
        run_start = None
        for i in range(len(xs_s) - 1):
            x0, x1 = xs_s[i], xs_s[i + 1]
            if x1 - x0 < 1e-9:
                continue
            cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
            owner = None
            for p in scene.table.patches:
                if abs(cx - p.center[0]) < p.size[0] / 2 and abs(cy - p.center[1]) < p.size[1] / 2:
                    owner = p
            if owner is None:
                run_start = x0 if run_start is None else run_start
                continue
            if run_start is not None:
                tiles.append(SurfaceTile(f"table_{n}", (run_start, y0), (x0, y1), scene.table.friction, False))
                n += 1
                run_start = None
            tiles.append(SurfaceTile(f"patch_{owner.name}_{n}", (x0, y0), (x1, y1), owner.friction, True))
            n += 1
        if run_start is not None:
            tiles.append(SurfaceTile(f"table_{n}", (run_start, y0), (xs_s[-1], y1), scene.table.friction, False))
            n += 1
    return tiles


def _lookat_xyaxes(position, lookat) -> list[float]:
    """MuJoCo camera ``xyaxes`` for a camera at ``position`` looking at ``lookat`` with +z up."""
    p, t = np.asarray(position, float), np.asarray(lookat, float)
    fwd = t - p
    fwd /= np.linalg.norm(fwd)
    x = np.cross(fwd, [0.0, 0.0, 1.0])
    if np.linalg.norm(x) < 1e-6:
        x = np.array([0.0, -1.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(x, fwd)
    return [*x, *y]


def _add_camera(spec: mujoco.MjSpec, cam: CameraSpec) -> None:
    spec.worldbody.add_camera(
        name=cam.name, pos=list(cam.position_m), xyaxes=_lookat_xyaxes(cam.position_m, cam.lookat_m),
        fovy=cam.fovy_deg, resolution=[cam.width, cam.height],
    )


def _object_geoms(obj) -> list[dict]:
    """Geom specs (type, size, pos, quat, mesh vertices/faces) of a scene object in its own frame."""
    shape = obj.shape
    if shape == "box":
        return [dict(type=mujoco.mjtGeom.mjGEOM_BOX, size=[s / 2 for s in obj.size], pos=[0, 0, 0])]
    if shape == "cylinder":
        r, h = obj.size
        return [dict(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[r, h / 2, 0], pos=[0, 0, 0])]
    if shape == "compound":
        out = []
        for part in obj.parts:
            yaw = math.radians(part.yaw)
            out.append(
                dict(type=mujoco.mjtGeom.mjGEOM_BOX, size=[s / 2 for s in part.size], pos=list(part.pos),
                     quat=[math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)])
            )
        return out
    if shape == "mesh":
        return [dict(type=mujoco.mjtGeom.mjGEOM_MESH, vertices=v, faces=f) for v, f in obj.convex_pieces()]
    raise ValueError(f"object {obj.name!r}: unsupported shape {shape!r}")


def _geom_volume(g: dict) -> float:
    t, s = g["type"], g.get("size")
    if t == mujoco.mjtGeom.mjGEOM_BOX:
        return 8.0 * s[0] * s[1] * s[2]
    if t == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return math.pi * s[0] ** 2 * 2 * s[1]
    v, f = g["vertices"], g["faces"]
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return float(abs(np.einsum("ij,ij->i", a, np.cross(b, c)).sum()) / 6.0)


def build_world_spec(scene: Scene, config: WorldConfig) -> mujoco.MjSpec:
    """The complete world as an (uncompiled) spec."""
    spec = mujoco.MjSpec()
    spec.modelname = f"dexmove_{scene.name}".replace(" ", "_")
    spec.compiler.degree = False  # every angle in the spec is radians
    opt = spec.option
    opt.timestep = config.timestep_s
    opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC  # isotropic friction; also faster here than pyramidal
    opt.iterations = config.solver_iterations
    spec.visual.global_.offwidth = max(config.camera_width, 640)
    spec.visual.global_.offheight = max(config.camera_height, 480)
    spec.stat.center = [0.0, 0.0, 0.1]
    spec.stat.extent = 1.2
    wb = spec.worldbody

    wb.add_light(name="key", pos=[0.0, 0.0, 2.0], dir=[0.0, 0.0, -1.0], diffuse=[0.7, 0.7, 0.7],
                 type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, castshadow=False)
    wb.add_light(name="fill", pos=[-1.0, 1.0, 1.5], dir=[1.0, -1.0, -1.0], diffuse=[0.3, 0.3, 0.3],
                 castshadow=False)

    # Floor: catches objects that leave the table.
    wb.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[FLOOR_HALF_SIZE_M, FLOOR_HALF_SIZE_M, 0.1],
                pos=[0, 0, config.floor_z_m],
                rgba=[0.35, 0.35, 0.38, 1], contype=COLLIDE_SURFACE, conaffinity=COLLIDE_OBJECT | COLLIDE_HAND)

    # Table top: tiles flush at z = 0. Surfaces collide with objects only through explicit pairs.
    tiles = tile_table(scene)
    th = config.table_thickness_m
    for t in tiles:
        cx, cy = 0.5 * (t.lower[0] + t.upper[0]), 0.5 * (t.lower[1] + t.upper[1])
        hx, hy = 0.5 * (t.upper[0] - t.lower[0]), 0.5 * (t.upper[1] - t.lower[1])
        wb.add_geom(name=t.name, type=mujoco.mjtGeom.mjGEOM_BOX, size=[hx, hy, th / 2], pos=[cx, cy, -th / 2],
                    rgba=list(PATCH_RGBA if t.is_patch else TABLE_RGBA), friction=[t.friction, 0.005, 0.0001],
                    contype=COLLIDE_SURFACE, conaffinity=0)
    sx, sy = scene.table.size
    for k, (lx, ly) in enumerate([(1, 1), (1, -1), (-1, 1), (-1, -1)]):
        leg_h = -config.floor_z_m - th
        wb.add_geom(name=f"leg_{k}", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.02, 0.02, leg_h / 2],
                    pos=[lx * (sx / 2 - 0.04), ly * (sy / 2 - 0.04), -th - leg_h / 2], rgba=list(TABLE_RGBA),
                    contype=0, conaffinity=0)

    # Objects.
    for obj in scene.objects:
        bname = object_body_name(obj.name)
        pose = obj.pose2d
        z = obj.rest_height()
        body = wb.add_body(name=bname, pos=[pose.x, pose.y, z],
                           quat=[math.cos(pose.yaw / 2), 0, 0, math.sin(pose.yaw / 2)])
        body.add_freejoint(name=f"{bname}_free")
        geoms = _object_geoms(obj)
        vols = np.array([_geom_volume(g) for g in geoms])
        mu = obj.friction if obj.friction is not None else DEFAULT_OBJECT_FRICTION
        rgba = list(obj.rgba())
        for k, (g, vol) in enumerate(zip(geoms, vols, strict=True)):
            kw = dict(name=f"{bname}_{k}", type=g["type"], rgba=rgba, friction=[mu, 0.005, 0.0001],
                      contype=COLLIDE_OBJECT, conaffinity=COLLIDE_OBJECT | COLLIDE_HAND,
                      mass=float(obj.mass * vol / vols.sum()), condim=config.object_condim)
            if g["type"] == mujoco.mjtGeom.mjGEOM_MESH:
                mesh_name = f"{bname}_mesh_{k}"
                spec.add_mesh(name=mesh_name, uservert=np.asarray(g["vertices"], float).ravel().tolist(),
                              userface=np.asarray(g["faces"], int).ravel().tolist())
                kw["meshname"] = mesh_name
            else:
                kw["size"] = list(g["size"])
                kw["pos"] = list(g["pos"])
                if "quat" in g:
                    kw["quat"] = list(g["quat"])
            body.add_geom(**kw)
        # Explicit object-surface pairs with mixed friction.
        for k in range(len(geoms)):
            for t in tiles:
                f = combine_friction(mu, t.friction, scene.table.friction_combine)
                spec.add_pair(name=f"pair_{bname}_{k}_{t.name}", geomname1=f"{bname}_{k}", geomname2=t.name,
                              condim=config.object_condim,
                              friction=[f, f, config.torsional_friction_m, 0.0001, 0.0001])

    # Commanded wrist (mocap); the hand welded to it (floating) or on the FR3's flange.
    home = config.home_wrist_pose
    target = wb.add_body(name="wrist_target", mocap=True, pos=list(home.position), quat=list(home.quat))
    target.add_site(name="wrist_target_site", size=[0.006, 0, 0], rgba=[0, 1, 0, 0.5])
    if config.arm == "fr3":
        root = _add_arm_and_hand(spec, config)
    else:
        root = add_allegro_hand(spec, wb, config.hand)
        root.pos = list(home.position)
        root.quat = list(home.quat)
        root.add_freejoint(name="hand_free")
        weld = spec.add_equality(name="wrist_weld", type=mujoco.mjtEq.mjEQ_WELD, name1="wrist_target",
                                 name2="hand_root", objtype=mujoco.mjtObj.mjOBJ_BODY)
        weld.solref = list(config.wrist_weld_solref)
        # anchor (3), relative position (3), relative quaternion (4), torque scale: hand frame == wrist target
        data = np.zeros(len(weld.data))
        data[6], data[10] = 1.0, 1.0
        weld.data = data
    root.add_site(name="wrist", size=[0.005, 0, 0], rgba=[0, 1, 0, 1])
    # Hand links that touch by construction (not a self-collision): thumb base/proximal against the palm.
    if config.hand.self_collision:
        for a, b in (("palm", "th_proximal"), ("palm", "th_medial"), ("ff_base", "mf_base"),
                     ("mf_base", "rf_base")):
            spec.add_exclude(bodyname1=a, bodyname2=b)

    cams = config.cameras or default_cameras(scene.table.size, config.camera_width, config.camera_height)
    for cam in cams:
        _add_camera(spec, cam)
    markers = getattr(config, "markers", None)  # a MarkedWorldConfig: ArUco plates on the objects
    if markers is not None:
        add_marker_plates(spec, markers)
    return spec


MOUNT_MASS_KG = 0.2
"""The adapter plate between flange and hand (aluminium, about 80 mm across and 20 mm thick)."""


def _add_arm_and_hand(spec: mujoco.MjSpec, config: WorldConfig):
    """The FR3 at its base pose with the mount and the hand on its flange; returns ``hand_root``.

    The arm and its load are gravity-compensated (``gravcomp``), as the FR3's controller does with the
    hand's mass configured; the fingers are not (as on the floating wrist).
    """
    fr3 = config.fr3
    build = build_fr3(spec, fr3.arm)
    for name in build.link_names[1:]:
        spec.body(name).gravcomp = 1.0
    build.flange.gravcomp = 1.0
    mount = fr3.mount_pose()
    plate = build.flange.add_body(name=f"{fr3.arm.prefix}mount", pos=list(mount.position), quat=list(mount.quat),
                                  gravcomp=1.0)
    half = fr3.mount.length_m / 2
    plate.add_geom(name=f"{fr3.arm.prefix}mount_plate", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                   size=[fr3.mount.radius_m, half, 0], pos=[0, 0, -half], mass=MOUNT_MASS_KG,
                   rgba=list(fr3.arm.rgba_joint), contype=fr3.arm.contype, conaffinity=fr3.arm.conaffinity)
    spec.add_exclude(name=f"{build.link_names[-1]}__mount", bodyname1=build.link_names[-1], bodyname2=plate.name)
    return add_allegro_hand(spec, plate, config.hand)


def apply_com_offsets(spec: mujoco.MjSpec, model: mujoco.MjModel, scene: Scene) -> bool:
    """Move each object's centre of mass to ``obj.center_of_mass()`` where ``com_offset`` is non-zero.

    Mass and rotational inertia stay as computed from the geoms (a uniform-density estimate), the CoM
    is moved. Needs a first compiled ``model``; returns True if the spec changed (compile again).
    """
    changed = False
    for obj in scene.objects:
        if not np.any(np.asarray(obj.com_offset)):
            continue
        b = model.body(object_body_name(obj.name)).id
        body = spec.body(object_body_name(obj.name))
        body.explicitinertial = True
        body.mass = float(model.body_mass[b])
        body.ipos = list(np.asarray(obj.center_of_mass(), dtype=float))
        body.iquat = list(model.body_iquat[b])
        body.inertia = list(model.body_inertia[b])
        changed = True
    return changed


__all__ = ["apply_com_offsets", "build_world_spec", "tile_table", "SurfaceTile", "COLLIDE_SELF"]

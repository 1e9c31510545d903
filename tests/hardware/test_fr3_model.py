"""The FR3 arm model built with MjSpec: structure, kinematics against the DH table, contacts, servos.

Reference values are typed in from ``shared/reference/franka_fr3.md`` rather than imported, so a typo in
the model's constants fails here.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from hardware.models.fr3 import COLLISION_GROUP, VISUAL_GROUP, Fr3Config, build_fr3, fr3_base_transform
from hardware.models.fr3_kinematics import fr3_forward_kinematics

REF_RANGES_RAD = [(-2.7437, 2.7437), (-1.7837, 1.7837), (-2.9007, 2.9007), (-3.0421, -0.1518),
                  (-2.8065, 2.8065), (0.5445, 4.5169), (-3.0159, 3.0159)]
REF_MASSES_KG = [2.927, 2.936, 2.245, 2.616, 2.327, 1.817, 0.627]
REF_KP = [4500, 4500, 3500, 3500, 2000, 2000, 2000]
REF_HOME_RAD = [0, 0, 0, -1.5708, 0, 1.5708, -0.7853]
MASS_TOLERANCE_KG = 7 * 0.0005  # seven masses given to the gram


def _compiled(config: Fr3Config | None = None):
    build = build_fr3(None, config or Fr3Config())
    model = build.spec.compile()
    return build, model, mujoco.MjData(model)


def _site_pose(model, data, name: str) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = data.site(name).xmat.reshape(3, 3)
    t[:3, 3] = data.site(name).xpos
    return t


def _rotation_angle_rad(r: np.ndarray) -> float:
    return math.acos(max(-1.0, min(1.0, (np.trace(r) - 1.0) / 2.0)))


def test_compiles_with_seven_joints_and_servos():
    build, model, _ = _compiled()
    assert model.njnt == 7 and model.nq == 7 and model.nu == 7
    assert all(model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE for j in range(7))
    assert build.joint_names == tuple(f"fr3_joint{i}" for i in range(1, 8))
    assert model.site("fr3_flange").id >= 0 and model.body("fr3_flange").id >= 0
    key = model.key("home")
    np.testing.assert_allclose(key.qpos, REF_HOME_RAD)
    np.testing.assert_allclose(key.ctrl, REF_HOME_RAD)


def test_joint_ranges_and_servo_gains_match_reference():
    _, model, _ = _compiled()
    np.testing.assert_array_equal(model.jnt_range, np.array(REF_RANGES_RAD))
    assert all(model.jnt_limited)
    np.testing.assert_array_equal(model.actuator_ctrlrange, np.array(REF_RANGES_RAD))
    np.testing.assert_allclose(model.actuator_gainprm[:, 0], REF_KP)
    np.testing.assert_allclose(model.actuator_biasprm[:, 1], -np.array(REF_KP, dtype=float))
    np.testing.assert_allclose(model.actuator_biasprm[:, 2], -np.array(REF_KP) / 10.0)
    np.testing.assert_allclose(model.actuator_forcerange[:, 1], [87, 87, 87, 87, 12, 12, 12])
    np.testing.assert_allclose(model.dof_armature, [0.195] * 4 + [0.074] * 3)
    np.testing.assert_allclose(model.dof_frictionloss, [1.137] * 4 + [0.763, 0.44, 0.248])


def test_masses_match_reference():
    _, model, _ = _compiled()
    links = [model.body(f"fr3_link{i}").id for i in range(1, 8)]
    np.testing.assert_allclose(model.body_mass[links], REF_MASSES_KG, atol=1e-9)
    total = float(model.body_subtreemass[model.body("fr3_link1").id])
    assert abs(total - sum(REF_MASSES_KG)) < MASS_TOLERANCE_KG
    assert abs(total - 15.495) < MASS_TOLERANCE_KG


def test_dh_forward_kinematics_known_pose():
    """All joints at zero: straight up, flange at (a6, 0, d1 + d3 + d5 - d_flange) pointing down."""
    t = fr3_forward_kinematics(np.zeros(7))
    np.testing.assert_allclose(t[:3, 3], [0.088, 0.0, 0.333 + 0.316 + 0.384 - 0.107], atol=1e-12)
    np.testing.assert_allclose(t[:3, 2], [0.0, 0.0, -1.0], atol=1e-12)


@pytest.mark.parametrize("base", [((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), ((-0.45, 0.12, 0.02), (0.01, -0.02, 0.7))])
def test_mujoco_flange_equals_dh_forward_kinematics(base):
    config = Fr3Config(base_position_m=base[0], base_rpy_rad=base[1])
    build, model, data = _compiled(config)
    base_t = fr3_base_transform(config)
    lo, hi = model.jnt_range[:, 0], model.jnt_range[:, 1]
    rng = np.random.default_rng(7)
    configs = [np.array(REF_HOME_RAD, dtype=float)] + [rng.uniform(lo, hi) for _ in range(12)]
    for q in configs:
        data.qpos[build.qpos_addresses(model)] = q
        mujoco.mj_kinematics(model, data)
        sim = _site_pose(model, data, build.flange_site)
        dh = fr3_forward_kinematics(q, base_t)
        assert np.linalg.norm(sim[:3, 3] - dh[:3, 3]) < 1e-6, q
        assert _rotation_angle_rad(sim[:3, :3].T @ dh[:3, :3]) < 1e-6, q
        np.testing.assert_allclose(data.body(build.flange.name).xpos, sim[:3, 3], atol=1e-12)


def test_no_self_contact_at_home():
    build, model, data = _compiled()
    build.set_home(model, data)
    mujoco.mj_forward(model, data)
    assert data.ncon == 0, [(model.geom(c.geom1).name, model.geom(c.geom2).name) for c in data.contact]


def test_self_collision_only_between_non_adjacent_links():
    """Folding joint 6 to its upper limit brings link7 onto the forearm (link5): a contact; adjacent links
    overlap at every joint and never report one."""
    build, model, data = _compiled()
    q = np.array(REF_HOME_RAD, dtype=float)
    q[5] = REF_RANGES_RAD[5][1]
    data.qpos[:] = q
    mujoco.mj_forward(model, data)
    pairs = {tuple(sorted((model.body(model.geom_bodyid[c.geom1]).name,
                           model.body(model.geom_bodyid[c.geom2]).name))) for c in data.contact}
    assert ("fr3_link5", "fr3_link7") in pairs
    ids = {n: model.body(n).id for n in build.link_names}
    assert all(abs(ids[a] - ids[b]) > 1 for a, b in pairs)

    _, model_off, data_off = _compiled(Fr3Config(self_collision=False))
    data_off.qpos[:] = q
    mujoco.mj_forward(model_off, data_off)
    assert data_off.ncon == 0


def test_visual_and_collision_geoms_are_separate():
    _, model, _ = _compiled()
    visual = [g for g in range(model.ngeom) if model.geom(g).name.endswith("_visual")]
    collision = [g for g in range(model.ngeom) if g not in visual]
    assert visual and collision
    assert all(model.geom_group[g] == VISUAL_GROUP and model.geom_contype[g] == 0
               and model.geom_conaffinity[g] == 0 and model.geom_rgba[g, 3] == 1.0 for g in visual)
    assert all(model.geom_group[g] == COLLISION_GROUP and model.geom_contype[g] != 0 for g in collision)
    shapes = {int(mujoco.mjtGeom.mjGEOM_CAPSULE), int(mujoco.mjtGeom.mjGEOM_BOX)}
    assert all(int(model.geom_type[g]) in shapes for g in collision)
    _, bare, _ = _compiled(Fr3Config(visual_geoms=False))
    assert bare.ngeom == len(collision)


def test_servos_hold_home_under_gravity():
    build, model, data = _compiled()
    build.set_home(model, data)
    steps = int(round(1.0 / model.opt.timestep))
    worst = 0.0
    for _ in range(steps):
        mujoco.mj_step(model, data)
        worst = max(worst, float(np.max(np.abs(data.qpos - np.array(REF_HOME_RAD)))))
    assert worst < 0.01
    assert np.all(np.isfinite(data.qpos))


def test_adds_into_a_host_spec_under_a_parent():
    spec = mujoco.MjSpec()
    mount = spec.worldbody.add_body(name="mount", pos=[0.1, 0.0, 0.0])
    left = build_fr3(spec, Fr3Config(prefix="left_", base_position_m=(0.0, 0.3, 0.0)), parent=mount)
    right = build_fr3(spec, Fr3Config(prefix="right_", base_position_m=(0.0, -0.3, 0.0)), parent=mount)
    model = spec.compile()
    data = mujoco.MjData(model)
    assert model.nu == 14 and model.nkey == 0
    left.set_home(model, data)
    right.set_home(model, data)
    mujoco.mj_kinematics(model, data)
    mount_t = np.eye(4)
    mount_t[:3, 3] = [0.1, 0.0, 0.0]
    for build, y in ((left, 0.3), (right, -0.3)):
        cfg = Fr3Config(base_position_m=(0.0, y, 0.0))
        dh = fr3_forward_kinematics(np.array(REF_HOME_RAD), mount_t @ fr3_base_transform(cfg))
        np.testing.assert_allclose(data.site(build.flange_site).xpos, dh[:3, 3], atol=1e-9)


def test_config_rejects_bad_values():
    with pytest.raises(ValueError, match="7 values"):
        Fr3Config(kp_nm_per_rad=(1.0, 2.0))
    with pytest.raises(ValueError, match="outside the joint ranges"):
        Fr3Config(home_rad=(0, 0, 0, 0, 0, 1.5708, 0))

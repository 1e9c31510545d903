import numpy as np
import pytest

from hardware.geometry import Pose3D
from hardware.sim.tactile_model import SimTactileModel, TactileModelConfig
from hardware.tactile_layout import NUM_MARKERS, marker_layout

from .conftest import FINGERS_DOWN, place_above, straight_fingers_world

MIDDLE = 1


def test_zero_without_contact(small_scene):
    world = straight_fingers_world(small_scene)
    world.advance(0.2)
    readings = SimTactileModel(world).readings()
    assert len(readings) == 4
    for r in readings:
        assert r.field.shape == (NUM_MARKERS, 4)
        assert np.all(r.field == 0.0)
        assert r.depth_m == 0.0 and not r.in_contact
        assert np.all(np.isnan(r.contact_point))


def _hand_over_block(scene):
    """Straight fingers 2 mm above the heavy block's top (z = 5 cm); returns world, model, wrist x, y, z."""
    world = straight_fingers_world(scene)
    z0 = place_above(world, 0.0, 0.0, clearance_m=0.05 + 0.002)
    wx, wy = world.wrist_pose().position[:2]
    return world, SimTactileModel(world), wx, wy, z0


def _press(world, x, y, wrist_z0, press_m):
    world.set_wrist_target(Pose3D(np.array([x, y, wrist_z0 - press_m]), FINGERS_DOWN))
    world.advance(0.4)


def test_normal_grows_with_press_depth(heavy_scene):
    world, model, wx, wy, z0 = _hand_over_block(heavy_scene)
    depths, normals = [], []
    for press in (0.001, 0.003, 0.005, 0.008):
        _press(world, wx, wy, z0, 0.002 + press)
        r = model.readings()[MIDDLE]
        depths.append(r.depth_m)
        normals.append(r.field[:, 3].sum())
        assert r.in_contact
        # eq. 4: the indentation is r - distance(P_TIP, surface)
        tip_z = world.tip_positions()[MIDDLE, 2]
        assert abs(r.depth_m - (0.012 - (tip_z - 0.05))) < 2e-4
    assert all(b > a for a, b in zip(depths, depths[1:], strict=False)), depths
    assert all(b > a for a, b in zip(normals, normals[1:], strict=False)), normals
    assert depths[-1] > 1e-3


def _shear_world_vector(world, reading, finger):
    """Sum over markers of the shear encoded in V, mapped back to the table frame."""
    lay = marker_layout()
    R = world.tip_frames()[finger]
    V = reading.field
    local = (V[:, 0:1] * lay.e1 + V[:, 1:2] * lay.e2) * V[:, 2:3]
    return R @ local.sum(axis=0)


def _tangential_force_on_tip(world, finger):
    tip_geom = world.tip_geom_ids[finger]
    total = np.zeros(3)
    for c in world.contacts():
        if tip_geom in (c.geom1, c.geom2):
            f = c.force_world if c.geom2 == tip_geom else -c.force_world
            total += f - (f @ c.normal) * c.normal
    return total


@pytest.mark.parametrize("direction", [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)])
def test_shear_direction_follows_tangential_force(heavy_scene, direction):
    direction = np.array(direction)
    world, model, wx, wy, z0 = _hand_over_block(heavy_scene)
    _press(world, wx, wy, z0, 0.006)
    x, y = np.array([wx, wy]) + 0.01 * direction
    world.set_wrist_target(Pose3D(np.array([x, y, z0 - 0.006]), FINGERS_DOWN))
    world.advance(0.1)  # mid-drag: friction on the pad opposes the motion
    r = model.readings()[MIDDLE]
    s = _shear_world_vector(world, r, MIDDLE)
    f_t = _tangential_force_on_tip(world, MIDDLE)
    assert np.linalg.norm(f_t) > 0.2
    cos = s @ f_t / (np.linalg.norm(s) * np.linalg.norm(f_t))
    assert cos > 0.9, (direction, s, f_t)
    # the pad is dragged against the direction the finger moves
    assert s[:2] @ direction < 0


def test_noise_and_dropout_are_seeded(heavy_scene):
    world = straight_fingers_world(heavy_scene)
    cfg = TactileModelConfig(noise_std=0.1, marker_dropout_prob=0.2)
    a = SimTactileModel(world, cfg, np.random.default_rng(3)).readings()
    b = SimTactileModel(world, cfg, np.random.default_rng(3)).readings()
    for ra, rb in zip(a, b, strict=True):
        assert np.array_equal(ra.field, rb.field)
        assert np.array_equal(ra.marker_valid, rb.marker_valid)
    fields = np.stack([r.field for r in a])
    assert fields.min() >= -1.0 and fields.max() <= 1.0
    assert np.any(fields != 0.0)
    invalid = ~np.stack([r.marker_valid for r in a])
    assert invalid.any() and np.all(fields[invalid] == 0.0)


def test_reset_reference_zeroes_a_steady_press(heavy_scene):
    world, model, wx, wy, z0 = _hand_over_block(heavy_scene)
    _press(world, wx, wy, z0, 0.005)
    assert model.readings()[MIDDLE].depth_m > 5e-4
    model.reset_reference()
    r = model.readings()[MIDDLE]
    assert r.depth_m < 1e-4
    assert np.abs(r.field[:, 3]).max() < 0.05


def test_elastomer_force_indentation_curve_is_calibrated(heavy_scene):
    """The fingertip contact is calibrated like a silicone pad: ~1 mm at ~1 N, ~2 mm at ~5 N, ~2.7 mm at ~12 N."""
    world, model, wx, wy, z0 = _hand_over_block(heavy_scene)
    curve = []
    for press in (0.003, 0.004, 0.005):  # 1, 2 and 3 mm past first touch (2 mm clearance)
        _press(world, wx, wy, z0, press)
        r = model.readings()[MIDDLE]
        curve.append((r.depth_m, r.normal_force_n))
    (d1, f1), (d2, f2), (d3, f3) = curve
    assert 0.7e-3 < d1 < 1.2e-3 and 0.5 < f1 < 2.5, curve
    assert 1.6e-3 < d2 < 2.2e-3 and 2.5 < f2 < 10.0, curve
    assert 2.3e-3 < d3 < 3.1e-3 and 7.0 < f3 < 25.0, curve
    assert d1 < d2 < d3 and f1 < f2 < f3


class _OneContactWorld:
    """A stand-in world: the four fingertips at the origin with identity frames, and one contact of
    finger 0's tip geom (id 10) with an object (id 99) at unit direction ``u`` (fingertip frame),
    ``delta_m`` deep, pressed with ``force_n`` along -u."""

    tip_geom_ids = (10, 11, 12, 13)

    def __init__(self, u, delta_m, force_n=2.0):
        from hardware.sim.world import ContactInfo

        u = np.asarray(u, float) / np.linalg.norm(u)
        r = marker_layout().radius_m
        # geom1 = object, geom2 = fingertip: force_world is the force the object exerts on the tip
        self._contacts = [ContactInfo(99, 10, u * r, -u, -delta_m, -u * force_n)]

    def tip_positions(self):
        return np.zeros((4, 3))

    def tip_frames(self):
        return np.repeat(np.eye(3)[None], 4, axis=0)

    def contacts(self):
        return self._contacts


def _polar_dir(polar_deg):
    """Unit direction (fingertip frame) at ``polar_deg`` from the sensor axis, away from the palmar pad."""
    axis = marker_layout().axis
    away = np.cross(axis, [0.0, 1.0, 0.0])
    away /= np.linalg.norm(away)
    a = np.deg2rad(polar_deg)
    return np.cos(a) * axis + np.sin(a) * away


def test_a_contact_on_the_gel_reads_its_full_depth():
    world = _OneContactWorld(_polar_dir(40.0), 0.0015)
    r = SimTactileModel(world).readings()[0]
    assert r.in_contact and abs(r.depth_m - 0.0015) < 1e-9
    assert r.normal_force_n == pytest.approx(2.0)
    np.testing.assert_allclose(r.contact_point, _polar_dir(40.0) * marker_layout().radius_m, atol=1e-9)
    assert r.field[:, 3].max() > 0.3


def test_the_sensor_does_not_see_a_contact_on_the_shell():
    """The side of the cap, 120 deg from the sensor axis, is the rigid shell: the physics has a 1.5 mm
    contact there, the camera sees nothing (the old model reported 1.5 mm)."""
    world = _OneContactWorld(_polar_dir(120.0), 0.0015)
    r = SimTactileModel(world).readings()[0]
    assert r.depth_m == 0.0 and not r.in_contact and r.normal_force_n == 0.0
    assert np.all(np.isnan(r.contact_point)) and np.all(r.field == 0.0)
    whole_cap = SimTactileModel(world, TactileModelConfig(gel_polar_max_rad=np.inf)).readings()[0]
    assert whole_cap.in_contact and abs(whole_cap.depth_m - 0.0015) < 1e-9


def test_a_contact_just_beyond_the_gel_shows_what_reaches_its_edge():
    from hardware.tactile_layout import GEL_POLAR_MAX_DEG

    lay = marker_layout()
    world = _OneContactWorld(_polar_dir(GEL_POLAR_MAX_DEG + 20.0), 0.0015)
    r = SimTactileModel(world).readings()[0]
    expected = 0.0015 - lay.radius_m * (1.0 - np.cos(np.deg2rad(20.0)))
    assert r.in_contact and abs(r.depth_m - expected) < 1e-9 and r.depth_m < 0.0015
    # it shows at the gel's edge, on the contact's side
    edge = r.contact_point / lay.radius_m
    assert np.degrees(np.arccos(edge @ lay.axis)) == pytest.approx(GEL_POLAR_MAX_DEG)
    assert edge @ _polar_dir(GEL_POLAR_MAX_DEG) == pytest.approx(1.0)
    # shallower than the gap to the edge: nothing
    shallow = _OneContactWorld(_polar_dir(GEL_POLAR_MAX_DEG + 20.0), 0.0005)
    assert not SimTactileModel(shallow).readings()[0].in_contact


def test_gel_extent_must_be_positive():
    with pytest.raises(ValueError, match="gel_polar_max_rad"):
        TactileModelConfig(gel_polar_max_rad=0.0)

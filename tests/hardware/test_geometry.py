import math

import numpy as np
import pytest

from hardware.geometry import (
    Pose2D,
    Pose3D,
    axis_angle_to_quat,
    mat_to_quat,
    mat_to_rot6d,
    quat_to_axis_angle,
    quat_to_mat,
    rot6d_to_mat,
    rot_z,
    wrap_angle,
)

rng = np.random.default_rng(0)


def random_pose() -> Pose3D:
    q = rng.normal(size=4)
    return Pose3D(rng.normal(size=3), q)


def test_quat_matrix_roundtrip_and_orthonormal():
    for _ in range(50):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        R = quat_to_mat(q)
        assert np.allclose(R @ R.T, np.eye(3), atol=1e-12)
        assert math.isclose(np.linalg.det(R), 1.0, abs_tol=1e-12)
        q2 = mat_to_quat(R)
        assert np.isclose(abs(q @ q2), 1.0, atol=1e-10)


def test_axis_angle_roundtrip():
    for _ in range(50):
        v = rng.normal(size=3)
        v = v / np.linalg.norm(v) * rng.uniform(0, math.pi - 1e-3)
        assert np.allclose(quat_to_axis_angle(axis_angle_to_quat(v)), v, atol=1e-9)


def test_rigid_transform_keeps_distances_and_inverse():
    T = random_pose()
    pts = rng.normal(size=(20, 3))
    out = T.transform_points(pts)
    d_in = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
    d_out = np.linalg.norm(out[:, None] - out[None], axis=-1)
    assert np.allclose(d_in, d_out, atol=1e-12)
    assert np.allclose(T.inverse().transform_points(out), pts, atol=1e-12)


def test_compose_matches_matrix_product():
    A, B = random_pose(), random_pose()
    assert np.allclose(A.compose(B).matrix(), A.matrix() @ B.matrix(), atol=1e-12)
    assert A.compose(A.inverse()) == Pose3D.identity()


def test_rot6d_roundtrip_and_gram_schmidt():
    R = random_pose().rotation
    assert np.allclose(rot6d_to_mat(mat_to_rot6d(R)), R, atol=1e-12)
    noisy = mat_to_rot6d(R) + 0.05 * rng.normal(size=6)
    Rn = rot6d_to_mat(noisy)
    assert np.allclose(Rn @ Rn.T, np.eye(3), atol=1e-12)


def test_pose2d_compose_inverse_and_yaw():
    a = Pose2D(0.1, -0.2, 2.5)
    b = Pose2D(0.3, 0.05, 1.2)
    c = a.compose(b)
    assert np.allclose(c.matrix(), a.matrix() @ b.matrix(), atol=1e-12)
    ident = a.compose(a.inverse())
    assert abs(ident.x) < 1e-12 and abs(ident.y) < 1e-12 and abs(ident.yaw) < 1e-12
    assert math.isclose(a.to_pose3d().yaw, 2.5)
    assert math.isclose(Pose2D.from_degrees(0, 0, 90).yaw, math.pi / 2)
    assert math.isclose(a.yaw_error_to(Pose2D(0, 0, -3.0)), wrap_angle(-3.0 - 2.5))


def test_wrap_angle_range():
    vals = np.linspace(-20, 20, 401)
    w = wrap_angle(vals)
    assert np.all(w >= -math.pi) and np.all(w <= math.pi)
    assert np.allclose(np.cos(w), np.cos(vals)) and np.allclose(np.sin(w), np.sin(vals))
    assert np.allclose([wrap_angle(float(v)) for v in vals], w, atol=1e-12)  # floats and arrays wrap alike
    assert wrap_angle(0.3) == math.atan2(math.sin(0.3), math.cos(0.3))


def test_rot_z_and_yaw():
    assert np.allclose(rot_z(math.pi / 2) @ [1, 0, 0], [0, 1, 0])
    assert math.isclose(Pose3D.from_rotation(rot_z(0.7), np.zeros(3)).yaw, 0.7)


def test_pose3d_rejects_zero_quaternion():
    with pytest.raises(ValueError, match="quaternion"):
        Pose3D(np.zeros(3), np.zeros(4))


def test_pose3d_tilt_is_the_z_axis_angle_from_vertical():
    import math

    import numpy as np

    from hardware.geometry import Pose3D

    assert Pose3D.identity().tilt == 0.0
    half = math.sqrt(0.5)
    on_side = Pose3D(np.zeros(3), np.array([half, half, 0.0, 0.0]))  # 90 deg about x
    assert on_side.tilt == pytest.approx(math.pi / 2)
    upside_down = Pose3D(np.zeros(3), np.array([0.0, 1.0, 0.0, 0.0]))
    assert upside_down.tilt == pytest.approx(math.pi)

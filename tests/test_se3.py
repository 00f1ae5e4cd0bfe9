"""SE(3) toolbox: conversions round-trip and agree with scipy, inverses, projection, averaging, distances."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from irl_course.robot import se3


@pytest.fixture
def rotations():
    return se3.random_rotations(np.random.default_rng(0), 200)


def test_random_rotations_are_rotations(rotations):
    se3.check_rotations(rotations)
    assert rotations.shape == (200, 3, 3)


def test_quaternion_matches_scipy_and_round_trips(rotations):
    q = se3.matrix_to_quat(rotations)
    ref = Rotation.from_matrix(rotations).as_quat(scalar_first=True)
    ref[ref[:, 0] < 0] *= -1
    np.testing.assert_allclose(q, ref, atol=1e-12)
    assert np.all(q[:, 0] >= 0)
    np.testing.assert_allclose(se3.quat_to_matrix(q), rotations, atol=1e-12)
    np.testing.assert_allclose(se3.quat_to_matrix(-q), rotations, atol=1e-12)   # q and -q: one rotation


def test_quaternion_order_is_w_first():
    R = se3.quat_to_matrix([np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)])   # 90 deg about z
    np.testing.assert_allclose(R @ [1.0, 0, 0], [0, 1.0, 0], atol=1e-12)


def test_axis_angle_matches_scipy_and_round_trips(rotations):
    r = se3.matrix_to_axis_angle(rotations)
    np.testing.assert_allclose(r, Rotation.from_matrix(rotations).as_rotvec(), atol=1e-10)
    np.testing.assert_allclose(se3.axis_angle_to_matrix(r), rotations, atol=1e-12)
    np.testing.assert_allclose(se3.axis_angle_to_quat(r), se3.matrix_to_quat(rotations), atol=1e-12)


@pytest.mark.parametrize("angle", [0.0, 1e-12, 1e-6, 1.0, np.pi - 1e-7, np.pi])
def test_axis_angle_edge_angles(angle):
    axis = np.array([1.0, 2.0, -2.0]) / 3.0
    R = se3.axis_angle_to_matrix(angle * axis)
    np.testing.assert_allclose(R, Rotation.from_rotvec(angle * axis).as_matrix(), atol=1e-12)
    assert se3.rotation_angle(R) == pytest.approx(angle, abs=1e-9)
    back = se3.matrix_to_axis_angle(R)
    if angle < np.pi - 1e-3:
        np.testing.assert_allclose(back, angle * axis, atol=1e-9)
    else:   # at pi, axis and -axis are the same rotation
        np.testing.assert_allclose(se3.axis_angle_to_matrix(back), R, atol=1e-9)


def test_inverse_and_convention():
    rng = np.random.default_rng(1)
    T_a_b = se3.make_transform(se3.random_rotations(rng, 5), rng.normal(size=(5, 3)))
    np.testing.assert_allclose(se3.inverse(T_a_b) @ T_a_b, np.broadcast_to(np.eye(4), (5, 4, 4)), atol=1e-12)
    np.testing.assert_allclose(se3.inverse(T_a_b), np.linalg.inv(T_a_b), atol=1e-12)
    # T_a_b maps points of b into a: the origin of b lands on t, b's x axis on R[:, 0]
    np.testing.assert_allclose(se3.transform_points(T_a_b, np.zeros(3)), se3.translation(T_a_b))
    p = rng.normal(size=(5, 3))
    homog = np.einsum("nij,nj->ni", T_a_b, np.c_[p, np.ones(5)])[:, :3]
    np.testing.assert_allclose(se3.transform_points(T_a_b, p), homog, atol=1e-12)


def test_skew_and_vee():
    v, w = np.array([1.0, -2.0, 0.5]), np.array([0.3, 0.1, 4.0])
    np.testing.assert_allclose(se3.skew(v) @ w, np.cross(v, w))
    np.testing.assert_allclose(se3.vee(se3.skew(v)), v)


def test_project_to_so3_nearest_rotation_and_no_reflection(rotations):
    rng = np.random.default_rng(2)
    M = rotations[:20] + 0.05 * rng.normal(size=(20, 3, 3))
    R = se3.project_to_so3(M)
    se3.check_rotations(R)
    # nearer (Frobenius) than the rotation itself and than a few random neighbours of it
    for k in range(20):
        d = np.linalg.norm(R[k] - M[k])
        assert d <= np.linalg.norm(rotations[k] - M[k]) + 1e-12
        for _ in range(5):
            near = se3.axis_angle_to_matrix(0.02 * rng.normal(size=3)) @ R[k]
            assert d <= np.linalg.norm(near - M[k]) + 1e-12
    reflection = np.diag([1.0, 1.0, -1.0])
    assert np.linalg.det(se3.project_to_so3(reflection)) == pytest.approx(1.0)
    np.testing.assert_allclose(se3.project_to_so3(rotations), rotations, atol=1e-12)


def test_chordal_mean():
    rng = np.random.default_rng(3)
    R0 = se3.random_rotations(rng)
    noise = se3.axis_angle_to_matrix(0.01 * rng.normal(size=(500, 3)))
    mean = se3.chordal_mean(R0 @ noise)
    assert np.degrees(se3.rotation_distance(mean, R0)) < 0.1
    # symmetric pair about R0: the mean is R0 exactly
    d = se3.axis_angle_to_matrix(np.array([0.0, 0.0, 0.4]))
    np.testing.assert_allclose(se3.chordal_mean(np.stack([R0 @ d, R0 @ d.T])), R0, atol=1e-12)
    # the element-wise mean of the same pair is not a rotation
    assert abs(np.linalg.det(np.mean([R0 @ d, R0 @ d.T], axis=0)) - 1) > 1e-3
    with pytest.raises(se3.SE3Error, match="weights"):
        se3.chordal_mean(np.stack([R0, R0]), weights=[1.0])


def test_rotation_distance_geodesic(rotations):
    R1, R2 = rotations[:50], rotations[50:100]
    ref = (Rotation.from_matrix(R1).inv() * Rotation.from_matrix(R2)).magnitude()
    np.testing.assert_allclose(se3.rotation_distance(R1, R2), ref, atol=1e-10)
    np.testing.assert_allclose(se3.rotation_distance(R1, R1), 0.0, atol=1e-12)
    # invariance: left and right multiplication by a common rotation
    Q = rotations[150]
    np.testing.assert_allclose(se3.rotation_distance(Q @ R1, Q @ R2), ref, atol=1e-10)
    np.testing.assert_allclose(se3.rotation_distance(R1 @ Q, R2 @ Q), ref, atol=1e-10)


def test_pose_round_trip_and_errors():
    rng = np.random.default_rng(4)
    T = se3.make_transform(se3.random_rotations(rng, 4), rng.normal(size=(4, 3)))
    np.testing.assert_allclose(se3.pose_from_xyz_quat(*se3.pose_to_xyz_quat(T)), T, atol=1e-12)
    moved = T @ se3.make_transform(se3.axis_angle_to_matrix(np.array([0, 0.01, 0])), [0, 0, 0])
    dt, dr = se3.pose_errors(moved, T)
    np.testing.assert_allclose(dt, 0.0, atol=1e-12)
    np.testing.assert_allclose(dr, 0.01, atol=1e-12)


@pytest.mark.parametrize("bad, message", [
    (np.full((4, 4), np.nan), "NaN"),
    (np.diag([1.0, 1.0, 1.1, 1.0]), "not orthonormal"),
    (np.diag([1.0, 1.0, -1.0, 1.0]), "reflection"),
    (np.diag([1.0, 1.0, 1.0, 2.0]), "bottom row"),
    (np.eye(3), "shape"),
])
def test_check_transforms_rejects(bad, message):
    with pytest.raises(se3.SE3Error, match=message):
        se3.check_transforms(bad)


def test_zero_quaternion_rejected():
    with pytest.raises(se3.SE3Error, match="zero norm"):
        se3.quat_to_matrix([0.0, 0, 0, 0])

"""Checks for exercises/09_expert_data_and_calibration.ipynb.

Frames follow the course convention: ``T_a_b`` maps points from frame b into frame a.

Hand-solved case for the motion pair (exercise 9.1). Robot tool poses
``T_base_tool_i = [I, (1, 0, 0)]`` and ``T_base_tool_j = [Rz(90 deg), (1, 1, 0)]``:

    A_ij = T_base_tool_i^-1 T_base_tool_j = [I, (-1, 0, 0)] [Rz90, (1, 1, 0)] = [Rz90, (0, 1, 0)].

With the tracker 0.1 m along the tool's x axis, X = [I, (0.1, 0, 0)], B_ij = X^-1 A_ij X: A_ij moves X's
origin (0.1, 0, 0) to Rz90 (0.1, 0, 0) + (0, 1, 0) = (0, 1.1, 0), and X^-1 subtracts 0.1 in x, so
B_ij = [Rz90, (-0.1, 1.1, 0)]. (The VIVE world frame drops out of B: any T_world_base gives the same B.)

Hand-solved case for the projection (9.2): diag(3, 2, -1) has singular values 3, 2, 1; U V^T is the
reflection diag(1, 1, -1), and flipping the smallest singular direction gives the nearest rotation, I.

Hand-solved case for the mapping (9.3): T_world_base = [Rz(90 deg), (1, 2, 0)]. The world point (1, 2, 0)
is the base origin; (1, 3, 0) is one unit along world y from it, which is the base's +x axis: (1, 0, 0).
"""

from __future__ import annotations

import numpy as np

from irl_course.checks import call, exercise, expect_array, fail, passed
from irl_course.robot import se3

RZ90 = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


def _T(R, t) -> np.ndarray:
    return se3.make_transform(R, t)


def _random_pose(rng) -> np.ndarray:
    return _T(se3.random_rotations(rng), rng.uniform(-1, 1, 3))


def _expect_transform(ex: str, what: str, got, expected) -> None:
    expect_array(ex, what, got, expected, atol=1e-9)


@exercise("Exercise 9.1 (one motion pair)")
def motion_pair(fn) -> None:
    """Exercise 9.1: ``fn(T_base_tool_i, T_base_tool_j, T_world_tracker_i, T_world_tracker_j)`` returns (A_ij, B_ij)."""
    ex = "Exercise 9.1 (one motion pair)"
    Ti, Tj = _T(np.eye(3), [1.0, 0, 0]), _T(RZ90, [1.0, 1.0, 0])
    X = _T(np.eye(3), [0.1, 0, 0])
    W = _T(RZ90.T, [2.0, -1.0, 0.5])                       # any T_world_base: it must drop out of B
    Wi, Wj = W @ Ti @ X, W @ Tj @ X
    A_hand, B_hand = _T(RZ90, [0, 1.0, 0]), _T(RZ90, [-0.1, 1.1, 0])
    rng = np.random.default_rng(9)
    Xr, Wr = _random_pose(rng), _random_pose(rng)
    Tri, Trj = _random_pose(rng), _random_pose(rng)
    cases = [((Ti, Tj, Wi, Wj), A_hand, B_hand, "the hand-solved pair"),
             ((Tri, Trj, Wr @ Tri @ Xr, Wr @ Trj @ Xr), se3.inverse(Tri) @ Trj,
              se3.inverse(Xr) @ se3.inverse(Tri) @ Trj @ Xr, "a random pair")]
    for args, A_ref, B_ref, label in cases:
        got = call(ex, fn, *(a.copy() for a in args))
        if not isinstance(got, tuple) or len(got) != 2:
            fail(ex, f"return a tuple (A, B) of two 4 x 4 arrays, got {type(got).__name__}")
        A, B = got
        Ti_, Tj_, Wi_, Wj_ = args
        if isinstance(A, np.ndarray) and A.shape == (4, 4):
            if np.allclose(A, se3.inverse(Tj_) @ Ti_, atol=1e-9) and not np.allclose(A, A_ref, atol=1e-9):
                fail(ex, f"{label}: your A is T_base_tool_j^-1 T_base_tool_i = A_ji, the motion the other way; "
                         "A_ij = T_base_tool_i^-1 T_base_tool_j (Eq. 6.2): the inverse goes on pose i, on the left")
            if np.allclose(A, Ti_ @ Tj_, atol=1e-9):
                fail(ex, f"{label}: your A is T_base_tool_i T_base_tool_j, without an inverse; "
                         "A_ij = T_base_tool_i^-1 T_base_tool_j (Eq. 6.2)")
        _expect_transform(ex, f"A_ij for {label}", A, A_ref)
        if isinstance(B, np.ndarray) and B.shape == (4, 4) and np.allclose(B, Wi_ @ Wj_, atol=1e-9):
            fail(ex, f"{label}: your B is T_world_tracker_i T_world_tracker_j, without an inverse; "
                     "B_ij = T_world_tracker_i^-1 T_world_tracker_j (Eq. 6.3)")
        _expect_transform(ex, f"B_ij for {label}", B, B_ref)
    passed(ex, len(cases))


@exercise("Exercise 9.2 (projection onto SO(3))")
def project_to_so3(fn) -> None:
    """Exercise 9.2: ``fn(M)`` returns the rotation nearest to the 3 x 3 matrix M."""
    ex = "Exercise 9.2 (projection onto SO(3))"
    rng = np.random.default_rng(92)
    R0 = se3.random_rotations(rng)
    noisy = R0 + 0.3 * rng.normal(size=(3, 3))
    cases = [(np.eye(3), np.eye(3), "the identity"),
             (2.0 * R0, R0, "2 R (scaling must not matter)"),
             (noisy, se3.project_to_so3(noisy), "a noisy rotation"),
             (np.diag([3.0, 2.0, -1.0]), np.eye(3), "diag(3, 2, -1)")]
    for M, R_ref, label in cases:
        R = call(ex, fn, M.copy())
        if not isinstance(R, np.ndarray) or R.shape != (3, 3):
            expect_array(ex, f"the projection of {label}", R, R_ref)
        if not np.all(np.isfinite(R)):
            fail(ex, f"the projection of {label} contains NaN or inf")
        err = np.max(np.abs(R.T @ R - np.eye(3)))
        if err > 1e-8:
            fail(ex, f"the projection of {label} is not orthonormal (max |R^T R - I| = {err:.3g}); "
                     "normalising columns is not enough, use the SVD M = U S V^T and R = U V^T")
        if np.linalg.det(R) < 0:
            fail(ex, f"the projection of {label} has determinant -1: a reflection, not a rotation. "
                     "When det(U V^T) = -1, flip the sign of the last column of U (the smallest singular value)")
        if not np.allclose(R, R_ref, atol=1e-8):
            fail(ex, f"the projection of {label} is a rotation, but not the nearest one: |R - M| = "
                     f"{np.linalg.norm(R - M):.4f}, the nearest has {np.linalg.norm(R_ref - M):.4f} "
                     "(Gram-Schmidt / QR favours the first column; the SVD treats all three alike)")
    passed(ex, len(cases))


@exercise("Exercise 9.3 (mapping points into the base frame)")
def to_base(fn) -> None:
    """Exercise 9.3: ``fn(points_world, T_world_base)`` maps points (n, 3) into the base frame (Eq. 6.1)."""
    ex = "Exercise 9.3 (mapping points into the base frame)"
    W = _T(RZ90, [1.0, 2.0, 0.0])
    p_world = np.array([[1.0, 2.0, 0.0], [1.0, 3.0, 0.0], [1.0, 2.0, 0.5]])
    p_hand = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.5]])
    rng = np.random.default_rng(93)
    Wr = _random_pose(rng)
    p_base_r = rng.uniform(-1, 1, (5, 3))
    cases = [(p_world, W, p_hand, "the hand-solved points"),
             (se3.transform_points(Wr, p_base_r), Wr, p_base_r, "random points")]
    for pw, T, expected, label in cases:
        got = call(ex, fn, pw.copy(), T.copy())
        if isinstance(got, np.ndarray) and got.shape == expected.shape:
            if np.allclose(got, se3.transform_points(T, pw), atol=1e-9):
                fail(ex, f"{label}: you applied T_world_base itself, which maps base points into the world; "
                         "Eq. 6.1 needs its inverse, T_base_world = T_world_base^-1")
            if np.allclose(got, pw @ T[:3, :3] - T[:3, 3], atol=1e-9):
                fail(ex, f"{label}: you computed R^T p - t; the inverse of p -> R p + t is p -> R^T (p - t)")
        expect_array(ex, f"the base-frame points for {label}", got, expected, atol=1e-9)
    passed(ex, len(cases))

"""The chapter 09 checks accept correct answers and reject the stub and classic planted bugs."""

from __future__ import annotations

import numpy as np
import pytest

from irl_course.checks import ExerciseCheckFailed, ch09


def inv(T):
    R, t = T[:3, :3], T[:3, 3]
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = R.T, -R.T @ t
    return out


# -- correct answers --------------------------------------------------------------------------
def good_pair(Ti, Tj, Wi, Wj):
    return inv(Ti) @ Tj, inv(Wi) @ Wj


def good_projection(M):
    U, _, Vt = np.linalg.svd(M)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    return U @ D @ Vt


def good_to_base(points_world, T_world_base):
    R, t = T_world_base[:3, :3], T_world_base[:3, 3]
    return (points_world - t) @ R


def stub(*args, **kwargs):
    raise NotImplementedError


def test_correct_answers_pass(capsys):
    ch09.motion_pair(good_pair)
    ch09.project_to_so3(good_projection)
    ch09.to_base(good_to_base)
    assert capsys.readouterr().out.count("\u2714") == 3


def test_library_answers_pass(capsys):
    from irl_course.robot import calibration, se3
    ch09.project_to_so3(se3.project_to_so3)
    ch09.to_base(calibration.to_base)
    assert capsys.readouterr().out.count("\u2714") == 2


@pytest.mark.parametrize("check", [ch09.motion_pair, ch09.project_to_so3, ch09.to_base])
def test_stub_says_not_implemented(check):
    with pytest.raises(ExerciseCheckFailed, match="not implemented yet"):
        check(stub)


# -- planted bugs -----------------------------------------------------------------------------
@pytest.mark.parametrize("bug, message", [
    (lambda Ti, Tj, Wi, Wj: (inv(Tj) @ Ti, inv(Wj) @ Wi), "A_ji"),                     # wrong order
    (lambda Ti, Tj, Wi, Wj: (Ti @ Tj, Wi @ Wj), "without an inverse"),                   # missing inverse
    (lambda Ti, Tj, Wi, Wj: (Ti @ inv(Tj), Wi @ inv(Wj)), "A_ij for the hand-solved pair"),   # inverse on j
    (lambda Ti, Tj, Wi, Wj: (inv(Ti) @ Tj, Wi @ Wj), "your B is .* without an inverse"),  # B forgot it
    (lambda Ti, Tj, Wi, Wj: (inv(Ti) @ Tj, inv(Wi) @ Wj)[0], "tuple"),                   # returns A only
    (lambda Ti, Tj, Wi, Wj: (inv(Ti) @ Tj, inv(Ti) @ Tj), "B_ij"),                        # B = A
    (lambda Ti, Tj, Wi, Wj: ((inv(Ti) @ Tj)[:3, :3], inv(Wi) @ Wj), "shape"),            # rotation only
])
def test_motion_pair_bugs_are_caught(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=message):
        ch09.motion_pair(bug)


def no_det_fix(M):
    U, _, Vt = np.linalg.svd(M)
    return U @ Vt


def gram_schmidt(M):
    Q, R = np.linalg.qr(M)
    Q = Q * np.sign(np.diag(R))
    return Q * np.sign(np.linalg.det(Q))


@pytest.mark.parametrize("bug, message", [
    (no_det_fix, "reflection"),                                                    # forgets det(U V^T)
    (gram_schmidt, "not the nearest"),                                             # a rotation, not the nearest
    (lambda M: M / np.linalg.norm(M, axis=0), "not orthonormal"),                  # normalises columns only
    (lambda M: good_projection(M).T, "nearest"),                                   # transposed
    (lambda M: good_projection(M)[:2], "shape"),
    (lambda M: good_projection(M).tolist(), "numpy array"),
])
def test_projection_bugs_are_caught(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=message):
        ch09.project_to_so3(bug)


@pytest.mark.parametrize("bug, message", [
    (lambda p, T: p @ T[:3, :3].T + T[:3, 3], "applied T_world_base itself"),        # missing inverse
    (lambda p, T: p @ T[:3, :3] - T[:3, 3], r"R\^T p - t"),                          # inverse done wrong
    (lambda p, T: (p - T[:3, 3]) @ T[:3, :3].T, "expected"),                         # R p instead of R^T p
    (lambda p, T: np.c_[good_to_base(p, T), np.ones(len(p))], "shape"),              # homogeneous output
    (lambda p, T: p - T[:3, 3], "expected"),                                         # forgets the rotation
])
def test_to_base_bugs_are_caught(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=message):
        ch09.to_base(bug)

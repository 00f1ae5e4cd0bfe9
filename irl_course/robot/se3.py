"""Rigid-body transforms in 3-D: the small SE(3) toolbox that hand-eye calibration needs (chapter 09).

One convention, used everywhere in the course:

* ``T_a_b`` is a 4 x 4 homogeneous transform that **maps points from frame b into frame a**:
  ``p_a = T_a_b @ [p_b, 1]``. It is also the pose of frame b seen from frame a (its columns are b's axes
  and origin written in a). The thesis writes the same matrix as a "T" with ``a`` above and ``b`` below.
* Transforms chain when the inner frame names match: ``T_a_c = T_a_b @ T_b_c``; and ``inv(T_a_b) = T_b_a``.
* Lengths in metres, angles in radians.
* Quaternions are ``(w, x, y, z)``, scalar first, unit norm; :func:`matrix_to_quat` returns the one with
  ``w >= 0`` (q and -q are the same rotation).
* Axis-angle is a rotation vector ``r = angle * axis`` (shape ``(..., 3)``, angle in [0, pi]).

Every function takes stacks: an array of shape ``(..., 4, 4)`` (or ``(..., 3, 3)``, ``(..., 4)``,
``(..., 3)``) and works on all of them at once, so ``inverse(Ts)`` inverts n poses in one call.
The functions trust their input; :func:`check_transforms` is there to validate data from outside.
"""

from __future__ import annotations

import numpy as np


class SE3Error(ValueError):
    """An array that was meant to hold rotations or transforms does not."""


# -- building and taking apart ------------------------------------------------------------------
def make_transform(R, t) -> np.ndarray:
    """T = [[R, t], [0, 1]] from rotations (..., 3, 3) and translations (..., 3); they broadcast."""
    R, t = np.asarray(R, dtype=float), np.asarray(t, dtype=float)
    shape = np.broadcast_shapes(R.shape[:-2], t.shape[:-1])
    T = np.zeros(shape + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = t
    T[..., 3, 3] = 1.0
    return T


def rotation(T) -> np.ndarray:
    """The rotation blocks R of transforms (..., 4, 4)."""
    return np.asarray(T, dtype=float)[..., :3, :3]


def translation(T) -> np.ndarray:
    """The translations t of transforms (..., 4, 4)."""
    return np.asarray(T, dtype=float)[..., :3, 3]


def inverse(T) -> np.ndarray:
    """inv(T_a_b) = T_b_a = [[R^T, -R^T t], [0, 1]], exact (no general matrix inverse)."""
    R, t = rotation(T), translation(T)
    Rt = np.swapaxes(R, -1, -2)
    return make_transform(Rt, -np.einsum("...ij,...j->...i", Rt, t))


def transform_points(T_a_b, points_b) -> np.ndarray:
    """p_a = R p_b + t for points (..., 3) in frame b; T and the points broadcast over leading axes."""
    T_a_b, points_b = np.asarray(T_a_b, dtype=float), np.asarray(points_b, dtype=float)
    return np.einsum("...ij,...j->...i", T_a_b[..., :3, :3], points_b) + T_a_b[..., :3, 3]


def skew(v) -> np.ndarray:
    """[v]x, the (..., 3, 3) matrix with [v]x w = v x w."""
    v = np.asarray(v, dtype=float)
    S = np.zeros(v.shape[:-1] + (3, 3))
    S[..., 0, 1], S[..., 0, 2] = -v[..., 2], v[..., 1]
    S[..., 1, 0], S[..., 1, 2] = v[..., 2], -v[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -v[..., 1], v[..., 0]
    return S


def vee(S) -> np.ndarray:
    """The vector v of a skew matrix [v]x (the antisymmetric part is used if S is not exactly skew)."""
    S = np.asarray(S, dtype=float)
    return 0.5 * np.stack([S[..., 2, 1] - S[..., 1, 2], S[..., 0, 2] - S[..., 2, 0], S[..., 1, 0] - S[..., 0, 1]], -1)


# -- quaternions (w, x, y, z) --------------------------------------------------------------------
def quat_to_matrix(q) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of quaternions (..., 4) = (w, x, y, z); q is normalised first."""
    q = np.asarray(q, dtype=float)
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(norm < 1e-12):
        raise SE3Error("a quaternion of (near) zero norm is not a rotation")
    w, x, y, z = np.moveaxis(q / norm, -1, 0)
    R = np.stack([
        1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
    ], axis=-1)
    return R.reshape(q.shape[:-1] + (3, 3))


def matrix_to_quat(R) -> np.ndarray:
    """Unit quaternions (..., 4) = (w, x, y, z), w >= 0, of rotation matrices (..., 3, 3).

    Shepperd's method: of 4w^2, 4x^2, 4y^2, 4z^2 (all read off R's diagonal) the largest is computed
    from a square root and the other three from sums of off-diagonal pairs, so no division is ever
    by a small number, whatever the angle.
    """
    R = np.asarray(R, dtype=float)
    m00, m11, m22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    # candidate quaternions, each scaled by 4 times one of its components
    cands = np.stack([
        np.stack([1 + m00 + m11 + m22, R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1),
        np.stack([R[..., 2, 1] - R[..., 1, 2], 1 + m00 - m11 - m22, R[..., 0, 1] + R[..., 1, 0], R[..., 0, 2] + R[..., 2, 0]], -1),
        np.stack([R[..., 0, 2] - R[..., 2, 0], R[..., 0, 1] + R[..., 1, 0], 1 - m00 + m11 - m22, R[..., 1, 2] + R[..., 2, 1]], -1),
        np.stack([R[..., 1, 0] - R[..., 0, 1], R[..., 0, 2] + R[..., 2, 0], R[..., 1, 2] + R[..., 2, 1], 1 - m00 - m11 + m22], -1),
    ], axis=-2)                                                          # (..., 4 candidates, 4)
    diag = np.stack([1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22], -1)
    best = np.argmax(diag, axis=-1)
    q = np.take_along_axis(cands, best[..., None, None], axis=-2)[..., 0, :]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0, -q, q)


def quat_multiply(q1, q2) -> np.ndarray:
    """Hamilton product q1 q2 (the rotation q2 first, then q1), shapes (..., 4)."""
    w1, x1, y1, z1 = np.moveaxis(np.asarray(q1, dtype=float), -1, 0)
    w2, x2, y2, z2 = np.moveaxis(np.asarray(q2, dtype=float), -1, 0)
    return np.stack([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                     w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2], -1)


# -- axis-angle (rotation vectors) ---------------------------------------------------------------
def axis_angle_to_matrix(rotvec) -> np.ndarray:
    """exp([r]x): Rodrigues' formula R = I + (sin a / a) K + ((1 - cos a) / a^2) K^2, K = [r]x, a = |r|.

    The two coefficients use their Taylor series below a = 1e-4, so tiny rotations stay exact.
    """
    r = np.asarray(rotvec, dtype=float)
    a = np.linalg.norm(r, axis=-1)
    small = a < 1e-4
    a_safe = np.where(small, 1.0, a)
    c1 = np.where(small, 1 - a**2 / 6, np.sin(a_safe) / a_safe)
    c2 = np.where(small, 0.5 - a**2 / 24, (1 - np.cos(a_safe)) / a_safe**2)
    K = skew(r)
    return np.eye(3) + c1[..., None, None] * K + c2[..., None, None] * (K @ K)


def matrix_to_axis_angle(R) -> np.ndarray:
    """log(R) as a rotation vector (..., 3) with angle in [0, pi], through the quaternion (stable at 0 and pi)."""
    return quat_to_axis_angle(matrix_to_quat(R))


def quat_to_axis_angle(q) -> np.ndarray:
    """Rotation vector of quaternions (..., 4): angle = 2 atan2(|v|, w), axis = v / |v| (w >= 0 taken)."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    q = np.where(q[..., :1] < 0, -q, q)
    w, v = q[..., 0], q[..., 1:]
    s = np.linalg.norm(v, axis=-1)
    angle = 2 * np.arctan2(s, w)
    small = s < 1e-8
    scale = np.where(small, 2.0 / np.where(small, w, 1.0), angle / np.where(small, 1.0, s))
    return scale[..., None] * v


def axis_angle_to_quat(rotvec) -> np.ndarray:
    """q = (cos(a/2), sin(a/2) axis) for rotation vectors (..., 3)."""
    r = np.asarray(rotvec, dtype=float)
    a = np.linalg.norm(r, axis=-1)
    small = a < 1e-8
    half_sinc = np.where(small, 0.5, np.sin(a / 2) / np.where(small, 1.0, a))
    return np.concatenate([np.cos(a / 2)[..., None], half_sinc[..., None] * r], -1)


# -- poses from and to (x, y, z, qw, qx, qy, qz) -------------------------------------------------
def pose_from_xyz_quat(xyz, quat) -> np.ndarray:
    """Transforms (..., 4, 4) from positions (..., 3) and quaternions (..., 4) = (w, x, y, z)."""
    return make_transform(quat_to_matrix(quat), xyz)


def pose_to_xyz_quat(T) -> tuple[np.ndarray, np.ndarray]:
    """(positions (..., 3), quaternions (..., 4) with w >= 0) of transforms (..., 4, 4)."""
    return translation(T).copy(), matrix_to_quat(rotation(T))


# -- SO(3) projection, averaging and distance ----------------------------------------------------
def project_to_so3(M) -> np.ndarray:
    """The rotation nearest to M (..., 3, 3) in the Frobenius norm: U diag(1, 1, det(U V^T)) V^T.

    With M = U S V^T, U V^T is the nearest orthogonal matrix; if its determinant is -1 it is a
    reflection, and flipping the sign of the last singular direction gives the nearest rotation.
    """
    U, _, Vt = np.linalg.svd(np.asarray(M, dtype=float))
    d = np.sign(np.linalg.det(U @ Vt))
    d = np.where(d == 0, 1.0, d)
    D = np.zeros(U.shape[:-2] + (3,))
    D[..., 0] = D[..., 1] = 1.0
    D[..., 2] = d
    return (U * D[..., None, :]) @ Vt


def chordal_mean(R, weights=None) -> np.ndarray:
    """The chordal L2 mean of rotations R (n, ..., 3, 3) over the first axis: project_to_so3(sum_i w_i R_i).

    It minimises sum_i w_i ||R - R_i||_F^2 over rotations R. The plain element-wise mean that it
    projects is not a rotation in general (average a rotation with its opposite and you get 0).
    """
    R = np.asarray(R, dtype=float)
    w = np.ones(R.shape[0]) if weights is None else np.asarray(weights, dtype=float)
    if w.shape != (R.shape[0],) or np.any(w < 0) or w.sum() <= 0:
        raise SE3Error(f"weights should be {R.shape[0]} non-negative numbers with a positive sum")
    return project_to_so3(np.tensordot(w / w.sum(), R, axes=(0, 0)))


def rotation_angle(R) -> np.ndarray:
    """The angle (rad, in [0, pi]) of rotations (..., 3, 3), as atan2(|vee(R - R^T)|, tr R - 1).

    atan2 stays accurate at tiny angles, where arccos((tr R - 1) / 2) loses half its digits.
    """
    R = np.asarray(R, dtype=float)
    s = np.linalg.norm(vee(R), axis=-1)              # sin(angle)
    c = 0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1)  # cos(angle)
    return np.arctan2(s, c)


def rotation_distance(R1, R2) -> np.ndarray:
    """Geodesic distance (rad) between rotations: the angle of R1^T R2. Shapes (..., 3, 3) broadcast."""
    return rotation_angle(np.swapaxes(np.asarray(R1, dtype=float), -1, -2) @ np.asarray(R2, dtype=float))


def pose_errors(T_est, T_ref) -> tuple[np.ndarray, np.ndarray]:
    """(translation error |t_est - t_ref| in metres, rotation error in radians) of transforms (..., 4, 4)."""
    return (np.linalg.norm(translation(T_est) - translation(T_ref), axis=-1),
            rotation_distance(rotation(T_est), rotation(T_ref)))


def random_rotations(rng: np.random.Generator, n: int | None = None) -> np.ndarray:
    """Rotations drawn uniformly (Haar measure): normalised 4-D Gaussian quaternions. n=None gives one."""
    q = rng.standard_normal(4 if n is None else (n, 4))
    return quat_to_matrix(q)


# -- validation of data from outside -------------------------------------------------------------
def check_rotations(R, *, name: str = "R", atol: float = 1e-6) -> np.ndarray:
    """Return R (..., 3, 3) as floats, or raise SE3Error naming the first entry that is not a rotation.

    A rotation is finite, orthonormal (|R^T R - I| <= atol) and has determinant +1 (not a reflection).
    """
    R = np.asarray(R, dtype=float)
    if R.ndim < 2 or R.shape[-2:] != (3, 3):
        raise SE3Error(f"{name} should have shape (..., 3, 3), got {R.shape}")
    flat = R.reshape(-1, 3, 3)
    where = (lambda k: f"{name}[{k}]") if flat.shape[0] > 1 else (lambda k: name)
    finite = np.all(np.isfinite(flat), axis=(1, 2))
    if not finite.all():
        raise SE3Error(f"{where(np.argmin(finite))} contains NaN or inf")
    err = np.max(np.abs(np.swapaxes(flat, 1, 2) @ flat - np.eye(3)), axis=(1, 2))
    if np.any(err > atol):
        k = int(np.argmax(err > atol))
        raise SE3Error(f"{where(k)} is not orthonormal: max |R^T R - I| = {err[k]:.3g} > {atol:g}")
    det = np.linalg.det(flat)
    if np.any(det < 0):
        raise SE3Error(f"{where(int(np.argmax(det < 0)))} has determinant -1: a reflection, not a rotation")
    return R


def check_transforms(T, *, name: str = "T", atol: float = 1e-6) -> np.ndarray:
    """Return T (..., 4, 4) as floats, or raise SE3Error: shape, finite, bottom row [0 0 0 1], rotation block."""
    T = np.asarray(T, dtype=float)
    if T.ndim < 2 or T.shape[-2:] != (4, 4):
        raise SE3Error(f"{name} should have shape (..., 4, 4), got {T.shape}")
    flat = T.reshape(-1, 4, 4)
    where = (lambda k: f"{name}[{k}]") if flat.shape[0] > 1 else (lambda k: name)
    finite = np.all(np.isfinite(flat), axis=(1, 2))
    if not finite.all():
        raise SE3Error(f"{where(np.argmin(finite))} contains NaN or inf")
    bottom_ok = np.all(np.abs(flat[:, 3] - [0, 0, 0, 1]) <= atol, axis=1)
    if not bottom_ok.all():
        k = int(np.argmin(bottom_ok))
        raise SE3Error(f"{where(k)} has bottom row {flat[k, 3].tolist()}, expected [0, 0, 0, 1]")
    check_rotations(T[..., :3, :3], name=f"rotation block of {name}", atol=atol)
    return T

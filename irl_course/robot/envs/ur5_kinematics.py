"""UR5 kinematics in numpy: forward kinematics from the DH table and a damped-least-squares IK.

The DH parameters are Universal Robots' published table for the UR5 ("DH parameters for calculations of
kinematics and dynamics", Universal Robots support article, universal-robots.com), in the standard
(distal) Denavit-Hartenberg convention:

    T_{i-1,i}(theta_i) = Rot_z(theta_i) . Trans_z(d_i) . Trans_x(a_i) . Rot_x(alpha_i)

Frame 0 is the robot base (z up, the base sits on the table at z = 0), frame 6 the tool flange (the TCP of
this course: no tool offset). Lengths in metres, angles in radians.

Joint limits: the real UR5 turns every joint +-2 pi; the thesis used a "joint limited" UR5 with +-pi because
MoveIt had trouble with the full range (thesis §7.2.1), and so do we.

Every function is vectorised over leading axes: ``forward_kinematics(q)`` takes ``q`` of shape ``(..., 6)``.
The same functions drive the TCP simulation's workspace, the PyBullet UR5 (its URDF is generated from
this table, :mod:`irl_course.robot.envs.ur5_pybullet`) and the chapter's exercises.
"""

from __future__ import annotations

import math

import numpy as np

# -- the DH table (Universal Robots, UR5) ------------------------------------------------------------
D = np.array([0.089159, 0.0, 0.0, 0.10915, 0.09465, 0.0823])
A = np.array([0.0, -0.425, -0.39225, 0.0, 0.0, 0.0])
ALPHA = np.array([np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0])

# Published link masses (kg): base, shoulder, upper arm, forearm, wrist 1, wrist 2, wrist 3.
LINK_MASSES = np.array([3.7, 8.393, 2.275, 1.219, 1.219, 1.219, 0.1879])

JOINT_LIMITS = np.array([[-np.pi, np.pi]] * 6)  # the thesis's joint-limited UR5 (§7.2.1)
HOME = np.array([0.0, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0.0])  # elbow up, tool pointing down
SHOULDER = np.array([0.0, 0.0, D[0]])
_COS_ALPHA, _SIN_ALPHA = np.cos(ALPHA).tolist(), np.sin(ALPHA).tolist()
_EYE3 = np.eye(3)  # the shoulder joint's centre: the centre of the reachable sphere


def dh_transform(theta, d, a, alpha) -> np.ndarray:
    """One DH link transform Rot_z(theta) Trans_z(d) Trans_x(a) Rot_x(alpha), shape (..., 4, 4)."""
    theta = np.asarray(theta, dtype=float)
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    T = np.zeros(theta.shape + (4, 4))
    T[..., 0, 0], T[..., 0, 1], T[..., 0, 2], T[..., 0, 3] = ct, -st * ca, st * sa, a * ct
    T[..., 1, 0], T[..., 1, 1], T[..., 1, 2], T[..., 1, 3] = st, ct * ca, -ct * sa, a * st
    T[..., 2, 1], T[..., 2, 2], T[..., 2, 3] = sa, ca, d
    T[..., 3, 3] = 1.0
    return T


def link_frames(q) -> np.ndarray:
    """All frames T_0_i for i = 0..6 (frame 0 is the identity), shape (..., 7, 4, 4)."""
    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (6,):
        raise ValueError(f"joint configurations must have shape (..., 6), got {q.shape}")
    if q.ndim == 1:  # one configuration (every IK iteration): the same product in plain floats, ~5x faster
        T, frames = np.eye(4), [np.eye(4)]
        for i in range(6):
            ct, st, ca, sa = math.cos(q[i]), math.sin(q[i]), _COS_ALPHA[i], _SIN_ALPHA[i]
            T = T @ np.array([[ct, -st * ca, st * sa, A[i] * ct], [st, ct * ca, -ct * sa, A[i] * st],
                              [0.0, sa, ca, D[i]], [0.0, 0.0, 0.0, 1.0]])
            frames.append(T)
        return np.stack(frames)
    frames = np.empty(q.shape[:-1] + (7, 4, 4))
    frames[..., 0, :, :] = np.eye(4)
    for i in range(6):  # T_0_i = T_0_{i-1} T_{i-1,i}(q_i)
        frames[..., i + 1, :, :] = frames[..., i, :, :] @ dh_transform(q[..., i], D[i], A[i], ALPHA[i])
    return frames


def forward_kinematics(q) -> np.ndarray:
    """The tool-flange pose T_0_6(q), shape (..., 4, 4)."""
    return link_frames(q)[..., 6, :, :]


def tcp_position(q) -> np.ndarray:
    """The TCP position (..., 3) in the base frame."""
    return link_frames(q)[..., 6, :3, 3]


def position_jacobian(q) -> tuple[np.ndarray, np.ndarray]:
    """The TCP position and its geometric Jacobian J_v, shapes (..., 3) and (..., 3, 6).

    For a revolute joint i: column i of J_v = z_{i-1} x (p_6 - p_{i-1}), with z_{i-1} and p_{i-1} the axis
    and origin of frame i-1 (the frame joint i turns about)."""
    frames = link_frames(q)
    p = frames[..., 6, :3, 3]
    z = frames[..., :6, :3, 2]  # (..., 6, 3)
    o = frames[..., :6, :3, 3]
    v = p[..., None, :] - o
    J = np.stack([z[..., 1] * v[..., 2] - z[..., 2] * v[..., 1],  # z x v, written out (np.cross is slow)
                  z[..., 2] * v[..., 0] - z[..., 0] * v[..., 2],
                  z[..., 0] * v[..., 1] - z[..., 1] * v[..., 0]], axis=-1)  # (..., 6, 3)
    return p, np.swapaxes(J, -1, -2)


def within_limits(q, limits=JOINT_LIMITS) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    return np.all((q >= limits[:, 0]) & (q <= limits[:, 1]), axis=-1)


def inverse_kinematics(target, q0=HOME, *, tol: float = 1e-5, max_iters: int = 100, damping: float = 1e-3,
                       limits=JOINT_LIMITS, restarts: int = 8, rng: np.random.Generator | None = None,
                       ) -> tuple[np.ndarray, float]:
    """Joint angles that put the TCP at ``target`` (3,), started from ``q0`` (the previous solution).

    Damped least squares (Levenberg-Marquardt form): dq = J^T (J J^T + lambda^2 I)^-1 e, with the error
    e = target - p(q), the step clipped to 0.5 rad and q clipped into the joint limits after every step. Only
    the position is constrained (the reach tasks ignore the tool orientation); from the previous solution the
    minimum-norm DLS step keeps the arm close to where it was. When a start does not converge, up to
    ``restarts`` random configurations within the limits are tried. Returns ``(q, error_m)`` of the best try.
    """
    target = np.asarray(target, dtype=float)
    if target.shape != (3,) or not np.all(np.isfinite(target)):
        raise ValueError(f"the IK target must be 3 finite numbers (metres), got {target!r}")
    rng = np.random.default_rng(0) if rng is None else rng
    best_q, best_err = None, np.inf
    start = np.clip(np.asarray(q0, dtype=float), limits[:, 0], limits[:, 1])
    for attempt in range(restarts + 1):
        q = start.copy()
        for _ in range(max_iters):
            p, J = position_jacobian(q)
            e = target - p
            err = float(np.sqrt(e @ e))
            if err < tol:
                break
            dq = J.T @ np.linalg.solve(J @ J.T + damping**2 * _EYE3, e)
            scale = np.max(np.abs(dq)) / 0.5
            if scale > 1.0:
                dq /= scale
            q = np.clip(q + dq, limits[:, 0], limits[:, 1])
        else:
            err = float(np.linalg.norm(target - tcp_position(q)))
        if err < best_err:
            best_q, best_err = q, err
        if best_err < tol:
            break
        start = rng.uniform(limits[:, 0], limits[:, 1])
    return best_q, best_err


def sample_reachable(n: int, rng: np.random.Generator, *, limits=JOINT_LIMITS) -> tuple[np.ndarray, np.ndarray]:
    """n random joint configurations within the limits and their TCP positions: targets IK can reach."""
    q = rng.uniform(limits[:, 0], limits[:, 1], size=(n, 6))
    return q, tcp_position(q)

"""Hand-eye calibration of a VIVE tracker on a UR5 tool: AX = XB (thesis §6.2, Eq. 6.1-6.8).

The frames (convention of :mod:`irl_course.robot.se3`: ``T_a_b`` maps points from frame b into frame a):

* ``base``   the robot base. ``T_base_tool_i`` is the tool pose the robot reports at pose i.
* ``tool``   the robot tool flange; the tracker is screwed to it, so ``X = T_tool_tracker`` is fixed.
* ``tracker`` the VIVE tracker. ``T_world_tracker_i`` is what the VIVE system reports at pose i.
* ``world``  the VIVE system's own frame; ``T_world_base`` is fixed and unknown.

Walking the loop base -> tool -> tracker and base -> world -> tracker gives, at every pose i,

    T_world_tracker_i = T_world_base @ T_base_tool_i @ X.                                   (*)

Two unknowns. Take two poses i, j and eliminate T_world_base: from (*),
``T_world_base = T_world_tracker_i X^-1 T_base_tool_i^-1`` for every i, so

    T_world_tracker_i X^-1 T_base_tool_i^-1 = T_world_tracker_j X^-1 T_base_tool_j^-1
    =>  (T_base_tool_i^-1 T_base_tool_j) X = X (T_world_tracker_i^-1 T_world_tracker_j)
    =>  A_ij X = X B_ij,   A_ij = T_tooli_toolj (Eq. 6.2),   B_ij = T_trackeri_trackerj (Eq. 6.3).

A_ij is the pose of tool j seen from tool i (the tool's motion from pose i to pose j), B_ij the same
for the tracker. Both inverses sit on the left factor, on pose i. The thesis' Eq. 6.3
prints the left factor of B as "tracker_i <- base"; it is tracker_i <- world, the VIVE measurement
inverted (the robot base never enters B). Forgetting the inverse (``A = T_i @ T_j``) or inverting the
wrong factor (``T_i @ inv(T_j)``) still gives matrices, but AX = XB no longer holds for the true X, and a solver
returns a wrong X; the residuals (:func:`residuals`) show it.

Once X is known, every pose gives one estimate of T_world_base (Eq. 6.5):

    T_world_base = T_world_tracker_i @ X^-1 @ T_base_tool_i^-1,

and a recorded point of the expert maps into the base frame by Eq. 6.1,
``p_base = T_world_base^-1 p_world``. Eq. 6.5 averages the n estimates element by element; that mean
of rotation matrices is not a rotation, so here the rotations are averaged by their chordal mean
(:func:`irl_course.robot.se3.chordal_mean`) and the translations arithmetically.

Solvers: :func:`tsai_lenz` (Tsai & Lenz, cited by the thesis as 1988; Eq. 6.6-6.8) and
:func:`park_martin` (Park & Martin 1994), for comparison. Both solve the rotation first and the
translation from Eq. 6.8 by least squares. The entry point :func:`calibrate` validates the data, refuses degenerate
sessions with a clear message, runs a solver and reports residuals.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from irl_course.robot import se3
from irl_course.utils.validation import check_number


class CalibrationError(ValueError):
    """Calibration data that cannot determine X: the message says what is wrong with it."""


class CalibrationWarning(UserWarning):
    """Calibration data that can be solved but look suspect (noisier than declared, or partly mismatched)."""


# The tracker's per-axis orientation jitter assumed when the caller declares none: the VIVE figure of
# :class:`irl_course.robot.vive.ViveTracker` (chapter 09's default noise).
DEFAULT_ROTATION_NOISE_DEG = 0.2
# For valid data the median |angle(A_ij) - angle(B_ij)| is about sigma, the per-axis orientation jitter, and
# stayed below 4.6 sigma in 36,000 simulated sessions (3,000 each of 3, 4, 6 and 12 poses at sigma 0.2, 1 and
# 2 deg; the largest multiples at 3 poses). A tracker list that is reversed, shifted by one, shuffled or of
# other poses gives a median of 13-25 deg instead: 5 deg refuses 78-99 % of such 4-pose lists and all
# 12-pose ones. Above WARN_NOISE_FACTOR sigma: a CalibrationWarning; above REFUSE_NOISE_FACTOR sigma and
# ``max_angle_mismatch_deg``: a CalibrationError.
WARN_NOISE_FACTOR = 6.0
REFUSE_NOISE_FACTOR = 10.0
# Residual limits of :func:`check_residuals` (rms over the poses of the predicted against the measured tracker
# pose). Valid simulated sessions (360: 4, 8 and 16 poses, VIVE noise 1.5 mm / 0.2 deg and 5 mm / 1 deg, with and
# without occlusions) stayed below 5.2 deg and 37 mm; quaternions stored x, y, z, w or inverted tracker poses
# gave 16-22 deg and 250-480 mm (6 and 12 poses).
# A robot or VIVE pose farther than this from its origin is a unit or data error (the logs' reader allows 10 m).
MAX_ABS_POSITION_M = 1000.0
DEFAULT_MAX_RESIDUAL_DEG = 8.0
DEFAULT_MAX_RESIDUAL_MM = 100.0


# -- validation ---------------------------------------------------------------------------------
def _float_array(name: str, x) -> np.ndarray:
    """``x`` as a float array, or CalibrationError: text, dicts, ragged lists, 10**400, complex numbers."""
    try:
        arr = np.asarray(x)
        if arr.dtype.kind == "c":        # float() would drop the imaginary part with only a warning
            raise TypeError("complex numbers")
        return np.asarray(arr, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        raise CalibrationError(f"{name} should be an array of numbers ({type(exc).__name__}: {str(exc)[:80]})") from None


def check_session(T_base_tool, T_world_tracker, *, atol: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """Both pose lists as (n, 4, 4) float arrays, or CalibrationError: lengths, n >= 3, finite, rigid."""
    A, B = _float_array("T_base_tool", T_base_tool), _float_array("T_world_tracker", T_world_tracker)
    for name, T in (("T_base_tool", A), ("T_world_tracker", B)):
        if T.ndim != 3 or T.shape[1:] != (4, 4):
            raise CalibrationError(f"{name} should be a stack of poses of shape (n, 4, 4), got shape {T.shape}")
    if A.shape[0] != B.shape[0]:
        raise CalibrationError(f"the pose lists have different lengths: {A.shape[0]} robot poses (T_base_tool) "
                               f"but {B.shape[0]} tracker poses (T_world_tracker); pose i of each must be "
                               "recorded at the same moment")
    if A.shape[0] < 3:
        raise CalibrationError(f"hand-eye calibration needs at least 3 poses (2 motions about different axes), "
                               f"got {A.shape[0]}")
    for name, T in (("T_base_tool", A), ("T_world_tracker", B)):
        try:
            se3.check_transforms(T, name=name, atol=atol)
        except se3.SE3Error as exc:
            raise CalibrationError(str(exc)) from None
        far = np.abs(se3.translation(T)).max(axis=1) > MAX_ABS_POSITION_M
        if far.any():   # 1e308 m passes the rigidity check, then overflows to a NaN X
            raise CalibrationError(f"{name}[{int(np.argmax(far))}] is more than {MAX_ABS_POSITION_M:g} m from the origin; "
                                   "positions must be in metres")
    return A, B


# -- motion pairs (Eq. 6.2-6.3) -----------------------------------------------------------------
def pair_indices(n: int, pairs: str = "all") -> np.ndarray:
    """Index pairs (i, j): all i < j (the thesis' "all possible combinations"), or consecutive (i, i+1)."""
    if pairs == "all":
        i, j = np.triu_indices(n, k=1)
    elif pairs == "consecutive":
        i, j = np.arange(n - 1), np.arange(1, n)
    else:
        raise CalibrationError(f"pairs should be 'all' or 'consecutive', got {pairs!r}")
    return np.stack([i, j], axis=1)


def motion_pairs(T_base_tool, T_world_tracker, pairs: str = "all") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, ij) over the index pairs ij (m, 2), each (m, 4, 4):

        A_ij = T_base_tool_i^-1 T_base_tool_j           (Eq. 6.2)
        B_ij = T_world_tracker_i^-1 T_world_tracker_j   (Eq. 6.3)

    Pairs (j, i) are left out: A_ji = A_ij^-1 carries no new information.
    """
    T_base_tool, T_world_tracker = np.asarray(T_base_tool, float), np.asarray(T_world_tracker, float)
    ij = pair_indices(T_base_tool.shape[0], pairs)
    A = se3.inverse(T_base_tool[ij[:, 0]]) @ T_base_tool[ij[:, 1]]              # Eq. 6.2
    B = se3.inverse(T_world_tracker[ij[:, 0]]) @ T_world_tracker[ij[:, 1]]      # Eq. 6.3
    return A, B, ij


def check_motions(A, B, *, min_rotation_deg: float = 2.0, min_axis_spread: float = 0.05,
                  rotation_noise_deg: float = DEFAULT_ROTATION_NOISE_DEG, max_angle_mismatch_deg: float = 5.0) -> None:
    """Raise CalibrationError when the motions cannot determine X; warn when they look suspect.

    * no motion rotates by more than ``min_rotation_deg``: identical poses or pure translations;
    * all rotation axes (nearly) parallel: a rotation about that axis could be added to X unseen. The
      spread is the second singular value over the first of the stacked unit axes (0: one axis);
    * A_ij and B_ij are the same motion in two frames, so they rotate by the same angle, up to the
      tracker's noise. The median mismatch over the pairs is compared with ``rotation_noise_deg``
      (sigma, the tracker's per-axis orientation jitter, as declared by its maker or measured): over
      ``WARN_NOISE_FACTOR`` (6) sigma is more than that noise explains (:class:`CalibrationWarning`);
      over ``max(max_angle_mismatch_deg, REFUSE_NOISE_FACTOR sigma)`` (5 deg at the VIVE's 0.2 deg) the
      two lists are not of the same poses (different order, or one list is shifted): refused.

    The limit cannot be scaled by the spread of the mismatches themselves: a swapped list "shows" 20 deg
    of noise, so it would pass. Only a noise level declared independently of the data separates the two.
    """
    try:
        check_number("rotation_noise_deg", rotation_noise_deg, low=0.0)   # finite, >= 0; 10**400 refused
    except ValueError:
        raise CalibrationError(f"rotation_noise_deg should be a non-negative number of degrees (the tracker's "
                               f"per-axis orientation jitter), got {rotation_noise_deg!r:.40}") from None
    angle_A = np.degrees(se3.rotation_angle(se3.rotation(A)))
    angle_B = np.degrees(se3.rotation_angle(se3.rotation(B)))
    moving = angle_A > min_rotation_deg
    if not np.any(moving):
        raise CalibrationError(
            f"no two robot poses differ in orientation by more than {min_rotation_deg:g} deg (largest: "
            f"{angle_A.max():.3g} deg): identical poses or pure translations cannot determine the rotation of X; "
            "tilt the tool about at least two different axes")
    axes = se3.matrix_to_axis_angle(se3.rotation(A[moving]))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    s = np.linalg.svd(axes, compute_uv=False)
    spread = s[1] / s[0] if s.size > 1 else 0.0
    if spread < min_axis_spread:
        raise CalibrationError(
            f"all robot motions rotate about (nearly) one axis (axis spread {spread:.3g} < {min_axis_spread:g}): "
            "X's rotation about that axis and its translation along it are not determined; "
            "rotate the tool about at least two different axes")
    mismatch = np.median(np.abs(angle_A - angle_B))             # same motion => same angle (up to noise)
    refuse_at = max(max_angle_mismatch_deg, REFUSE_NOISE_FACTOR * rotation_noise_deg)
    warn_at = WARN_NOISE_FACTOR * rotation_noise_deg
    if mismatch > refuse_at:
        raise CalibrationError(
            f"the robot and tracker motions do not match: their rotation angles differ by {mismatch:.3g} deg "
            f"(median over pairs, limit {refuse_at:.3g} deg for a tracker noise of {rotation_noise_deg:g} deg); "
            "are pose i of T_base_tool and of T_world_tracker recorded at the same moment, in the same order?")
    if mismatch > warn_at:
        warnings.warn(
            f"the robot and tracker rotation angles differ by {mismatch:.3g} deg (median over pairs), more than "
            f"{WARN_NOISE_FACTOR:g} x the declared tracker noise of {rotation_noise_deg:g} deg explains: either the "
            "tracker is noisier than that (partly visible? pass its rotation_noise_deg) or some poses of the two "
            "lists do not correspond; check the residuals", CalibrationWarning, stacklevel=2)


# -- solvers --------------------------------------------------------------------------------------
def solve_translation(A, B, R_X) -> np.ndarray:
    """t_X from (R_A - I) t_X = R_X t_B - t_A stacked over all pairs, by least squares (Eq. 6.8)."""
    C = (se3.rotation(A) - np.eye(3)).reshape(-1, 3)
    d = (np.einsum("ij,pj->pi", R_X, se3.translation(B)) - se3.translation(A)).reshape(-1)
    t, *_ = np.linalg.lstsq(C, d, rcond=None)
    return t


def tsai_lenz_rotation(A, B) -> np.ndarray:
    """R_X of Tsai & Lenz from motion pairs (Eq. 6.6-6.7), in a form that has no 180-degree singularity.

    With P = 2 sin(theta / 2) axis (twice the vector part of the w >= 0 quaternion), the rotation
    R_X maps P_B onto P_A. Writing R_X by its Rodrigues vector P' = tan(phi / 2) axis_X (a Cayley
    transform, R_X = (I - [P']x)^-1 (I + [P']x)) turns R_X P_B = P_A into a linear equation:

        [P_A + P_B]x P' = P_B - P_A                                              (Eq. 6.6)

    Each pair gives a rank-2 block (the component along P_A + P_B is lost), so two pairs about
    different axes fix P'. Then P_X = 2 P' / sqrt(1 + |P'|^2) (Eq. 6.7), which is 2 sin(phi / 2) axis_X.

    As printed, Eq. 6.6 fails when X turns by 180 deg: P' = tan(90 deg) axis is infinite, and least
    squares returns a finite but wrong answer without complaint. A tracker mounted "face up" on a
    tool that points down is exactly such a case. Multiplying Eq. 6.6 by cos(phi / 2) removes the
    problem: with X's quaternion q = (w, v) = (cos(phi/2), sin(phi/2) axis_X), P' = v / w and

        [P_A + P_B]x v - (P_B - P_A) w = 0,

    homogeneous and linear in q; q is the right singular vector of the stacked (3 x 4) blocks with the
    smallest singular value, and P_X = 2 v (Eq. 6.7 without the division). Noise-free data give the
    same R_X as the printed form wherever that form works. From P_X, Tsai and Lenz build

        R_X = (1 - |P_X|^2 / 2) I + (P_X P_X^T + sqrt(4 - |P_X|^2) [P_X]x) / 2.
    """
    P_A = 2 * se3.matrix_to_quat(se3.rotation(A))[:, 1:]
    P_B = 2 * se3.matrix_to_quat(se3.rotation(B))[:, 1:]
    C = np.concatenate([-(P_B - P_A)[:, :, None], se3.skew(P_A + P_B)], axis=2).reshape(-1, 4)   # Eq. 6.6 x w
    # X's quaternion (w, v), up to sign. full_matrices=False: the full U would be (3P x 3P) for P pairs, i.e.
    # 135 GiB at 300 poses (P = 44,850); the thin one is (3P x 4) and gives the same right singular vectors.
    q = np.linalg.svd(C, full_matrices=False)[2][-1]
    # Eq. 6.7 gives P_X = 2 v; Tsai-Lenz' R(P_X) above, with sqrt(4 - |P_X|^2) = 2 w, is the quaternion's
    # rotation matrix, which is the form used here (it keeps full precision near 180 deg).
    return se3.quat_to_matrix(q)


def park_martin_rotation(A, B) -> np.ndarray:
    """R_X of Park & Martin: with alpha = log R_A and beta = log R_B (rotation vectors), alpha = R_X beta.

    The least-squares R_X maximises sum_ij alpha^T R_X beta = tr(R_X M), M = sum beta alpha^T, and is
    (M^T M)^(-1/2) M^T, the polar factor of M^T; computed here by SVD with the determinant fixed.
    """
    alpha = se3.matrix_to_axis_angle(se3.rotation(A))
    beta = se3.matrix_to_axis_angle(se3.rotation(B))
    M = beta.T @ alpha
    return se3.project_to_so3(M.T)


def tsai_lenz(T_base_tool, T_world_tracker, *, pairs: str = "all",
              rotation_noise_deg: float = DEFAULT_ROTATION_NOISE_DEG) -> np.ndarray:
    """X = T_tool_tracker by Tsai & Lenz (Eq. 6.2-6.8). Validates the data; see :func:`calibrate`."""
    return _solve(T_base_tool, T_world_tracker, tsai_lenz_rotation, pairs, rotation_noise_deg)


def park_martin(T_base_tool, T_world_tracker, *, pairs: str = "all",
                rotation_noise_deg: float = DEFAULT_ROTATION_NOISE_DEG) -> np.ndarray:
    """X = T_tool_tracker by Park & Martin, the same pairs and translation step as :func:`tsai_lenz`."""
    return _solve(T_base_tool, T_world_tracker, park_martin_rotation, pairs, rotation_noise_deg)


def _solve(T_base_tool, T_world_tracker, rotation_solver, pairs, rotation_noise_deg) -> np.ndarray:
    T_base_tool, T_world_tracker = check_session(T_base_tool, T_world_tracker)
    A, B, _ = motion_pairs(T_base_tool, T_world_tracker, pairs)
    check_motions(A, B, rotation_noise_deg=rotation_noise_deg)
    R_X = rotation_solver(A, B)
    return se3.make_transform(R_X, solve_translation(A, B, R_X))


SOLVERS = {"tsai_lenz": tsai_lenz, "park_martin": park_martin}


# -- the world frame and the base frame (Eq. 6.5, 6.1) ----------------------------------------------
def world_to_base(T_base_tool, T_world_tracker, X) -> np.ndarray:
    """T_world_base from n poses and X (Eq. 6.5): the mean of T_world_tracker_i X^-1 T_base_tool_i^-1.

    Rotations are averaged by their chordal mean (a rotation), translations arithmetically; the
    thesis' element-wise mean of the 4 x 4 matrices would leave a rotation block that is not orthonormal.
    """
    T_base_tool, T_world_tracker = check_session(T_base_tool, T_world_tracker)
    X = se3.check_transforms(_float_array("X", X), name="X")
    if X.shape != (4, 4):
        raise CalibrationError(f"X should be one transform of shape (4, 4), got shape {X.shape}")
    estimates = T_world_tracker @ se3.inverse(X) @ se3.inverse(T_base_tool)    # Eq. 6.5, one per pose
    return se3.make_transform(se3.chordal_mean(se3.rotation(estimates)), se3.translation(estimates).mean(axis=0))


def to_base(points_world, T_world_base) -> np.ndarray:
    """Map VIVE world-frame points (..., 3) or poses (..., 4, 4) into the robot base frame (Eq. 6.1).

    p_base = T_base_world p_world with T_base_world = T_world_base^-1.
    """
    T_base_world = se3.inverse(se3.check_transforms(_float_array("T_world_base", T_world_base), name="T_world_base"))
    p = _float_array("points_world", points_world)
    if p.ndim >= 2 and p.shape[-2:] == (4, 4):
        return T_base_world @ p
    if p.shape[-1:] != (3,):
        raise CalibrationError(f"points_world should have shape (..., 3) or (..., 4, 4), got {p.shape}")
    return se3.transform_points(T_base_world, p)


def predict_tracker(T_base_tool, X, T_world_base) -> np.ndarray:
    """Where the tracker should be seen at each robot pose: T_world_tracker_i = T_world_base T_base_tool_i X (*)."""
    return np.asarray(T_world_base) @ np.asarray(T_base_tool) @ np.asarray(X)


# -- residuals and the entry point ----------------------------------------------------------------
@dataclass
class Residuals:
    """How well a calibration explains its own data (no ground truth needed).

    ``pair_*``: per motion pair, the disagreement of A_ij X and X B_ij (rotation deg, translation mm).
    ``pose_*``: per pose, predicted T_world_base T_base_tool_i X against the measured T_world_tracker_i
    (thesis Eq. 6.9's comparison, here on the calibration poses themselves).
    """

    pair_rotation_deg: np.ndarray
    pair_translation_mm: np.ndarray
    pose_rotation_deg: np.ndarray
    pose_translation_mm: np.ndarray

    def summary(self) -> dict:
        rms = lambda x: float(np.sqrt(np.mean(np.square(x))))
        return {"pair_rotation_deg_rms": rms(self.pair_rotation_deg),
                "pair_translation_mm_rms": rms(self.pair_translation_mm),
                "pose_rotation_deg_rms": rms(self.pose_rotation_deg),
                "pose_translation_mm_rms": rms(self.pose_translation_mm),
                "pose_translation_mm_max": float(np.max(self.pose_translation_mm)),
                "worst_pose": int(np.argmax(self.pose_translation_mm))}

    def __str__(self) -> str:
        s = self.summary()
        return (f"AX = XB residual (rms over pairs): {s['pair_rotation_deg_rms']:.3f} deg, "
                f"{s['pair_translation_mm_rms']:.2f} mm\n"
                f"tracker pose residual (rms over poses): {s['pose_rotation_deg_rms']:.3f} deg, "
                f"{s['pose_translation_mm_rms']:.2f} mm (worst: pose {s['worst_pose']}, "
                f"{s['pose_translation_mm_max']:.2f} mm)")


def residuals(T_base_tool, T_world_tracker, X, T_world_base, *, pairs: str = "all") -> Residuals:
    """The :class:`Residuals` of a calibration (X, T_world_base) on the session it came from."""
    A, B, _ = motion_pairs(T_base_tool, T_world_tracker, pairs)
    pair_t, pair_r = se3.pose_errors(A @ X, X @ B)
    pose_t, pose_r = se3.pose_errors(predict_tracker(T_base_tool, X, T_world_base), T_world_tracker)
    return Residuals(np.degrees(pair_r), 1e3 * pair_t, np.degrees(pose_r), 1e3 * pose_t)


def check_residuals(res: Residuals, *, max_rotation_deg: float = DEFAULT_MAX_RESIDUAL_DEG,
                    max_translation_mm: float = DEFAULT_MAX_RESIDUAL_MM) -> None:
    """Raise :class:`CalibrationError` when the calibration does not explain its own data: the rms tracker pose
    residual above ``max_rotation_deg`` or ``max_translation_mm``.

    The angle check of :func:`check_motions` cannot catch a log whose quaternions are stored in another
    component order, or whose poses are inverted, because both keep the rotation angle of every motion; the
    residuals do. What no check can see: POSES and TRACKER swapped gives a consistent calibration of the
    inverse problem (X and T_world_base of the swapped frames), with small residuals.
    """
    s = res.summary()
    rot, trans = s["pose_rotation_deg_rms"], s["pose_translation_mm_rms"]
    if rot > max_rotation_deg or trans > max_translation_mm:
        raise CalibrationError(
            f"the calibration does not explain its own data: tracker pose residual {rot:.1f} deg / {trans:.0f} mm rms "
            f"(limits {max_rotation_deg:g} deg / {max_translation_mm:g} mm). Likely causes: quaternion components in "
            "another order than qw,qx,qy,qz (e.g. x, y, z, w); tracker poses inverted (tracker <- world instead of "
            "world <- tracker); rows of the two files not recorded at the same poses; positions in other units. "
            "If the data are right but noisy, raise the limits")


@dataclass
class Calibration:
    """The result of :func:`calibrate`: X = T_tool_tracker, T_world_base, and their residuals."""

    X: np.ndarray
    T_world_base: np.ndarray
    residuals: Residuals
    method: str
    n_poses: int

    @property
    def T_base_world(self) -> np.ndarray:
        return se3.inverse(self.T_world_base)


def calibrate(T_base_tool, T_world_tracker, *, method: str = "tsai_lenz", pairs: str = "all",
              rotation_noise_deg: float = DEFAULT_ROTATION_NOISE_DEG) -> Calibration:
    """Hand-eye calibration from n >= 3 simultaneous robot and tracker poses (thesis §6.2).

    ``T_base_tool``  (n, 4, 4): the tool poses the robot reports;
    ``T_world_tracker`` (n, 4, 4): the tracker poses the VIVE system reports, as reported (world <- tracker;
    do not invert them). ``method``: ``"tsai_lenz"`` (Eq. 6.6-6.8) or ``"park_martin"``.
    ``rotation_noise_deg``: the tracker's per-axis orientation jitter, which sets how far the robot's and
    the tracker's rotation angles may differ (:func:`check_motions`).
    Raises :class:`CalibrationError` on degenerate or grossly inconsistent data, and warns
    (:class:`CalibrationWarning`) when the data are noisier than ``rotation_noise_deg`` explains.
    """
    if not isinstance(method, str) or method not in SOLVERS:    # a list or dict: unhashable, a TypeError
        raise CalibrationError(f"method should be one of {sorted(SOLVERS)}, got {method!r}")
    T_base_tool, T_world_tracker = check_session(T_base_tool, T_world_tracker)
    X = SOLVERS[method](T_base_tool, T_world_tracker, pairs=pairs, rotation_noise_deg=rotation_noise_deg)
    T_world_base = world_to_base(T_base_tool, T_world_tracker, X)
    return Calibration(X, T_world_base, residuals(T_base_tool, T_world_tracker, X, T_world_base, pairs=pairs),
                       method, T_base_tool.shape[0])

"""The AX = XB consistency check (same motion => same rotation angle) scales with the tracker noise (issue 15).

Before the fix, a fixed 2-deg limit on the median angle discrepancy refused valid data from a tracker five
times noisier than the VIVE default (the jitter of a partly visible tracker): 32 of the 1,000 4-pose sessions
below.
At chapter 09's default noise it refused none of 20,000 (largest median 0.85 deg; with partly visible poses
kept, ``require_visible=False``, 1 of 20,000 at 2.05 deg).
"""

import warnings

import numpy as np
import pytest

from irl_course.robot import calibration, se3, vive
from irl_course.robot.calibration import CalibrationError, CalibrationWarning

N_SESSIONS = 1_000
N_POSES = 4


def four_pose_sessions(tracker: vive.ViveTracker, seed: int, n_sessions: int = N_SESSIONS, n_poses: int = N_POSES):
    """``n_sessions`` independent sessions of ``n_poses``: one long ``synthetic_session`` cut into pieces
    (its poses are drawn independently, so each piece is a session of its own; one call is much faster)."""
    s = vive.synthetic_session(n_sessions * n_poses, seed=seed, tracker=tracker)
    shape = (n_sessions, n_poses, 4, 4)
    return s.T_base_tool.reshape(shape), s.T_world_tracker.reshape(shape)


def outcomes(robot, tracker, *, check_only: bool = True, **kw) -> tuple[list, list]:
    """(refusal messages, warning messages) over a stack of sessions: of the consistency check that
    ``calibrate`` runs (``check_only``, 4x faster), or of ``calibrate`` itself."""
    refused, warned = [], []
    for A, B in zip(robot, tracker):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", CalibrationWarning)
            try:
                if check_only:
                    calibration.check_motions(*calibration.motion_pairs(A, B)[:2], **kw)
                else:
                    calibration.calibrate(A, B, **kw)
            except CalibrationError as exc:
                refused.append(str(exc))
        warned += [str(w.message) for w in caught if issubclass(w.category, CalibrationWarning)]
    return refused, warned


def test_valid_sessions_at_the_chapter_09_noise_are_accepted_silently():
    """1,000 4-pose sessions at the VIVE default noise (1.5 mm, 0.2 deg): none refused, none warned about."""
    refused, warned = outcomes(*four_pose_sessions(vive.ViveTracker(), seed=2024))
    assert refused == [] and warned == [], (refused[:3], warned[:3])


def test_valid_sessions_from_a_noisier_tracker_are_never_refused():
    """1,000 4-pose sessions with 1 deg of orientation jitter (5x the default): the old 2-deg limit refused
    32 of them; now none is refused. Most pass silently; those over 6 x the declared 0.2 deg are
    warned about, and none is when the caller declares the real noise."""
    noisy = vive.ViveTracker(rotation_sigma_deg=1.0)
    robot, tracker = four_pose_sessions(noisy, seed=7)
    refused, warned = outcomes(robot, tracker)
    assert refused == [], f"{len(refused)} of {N_SESSIONS} valid sessions refused, e.g. {refused[0]}"
    assert 0 < len(warned) < N_SESSIONS // 2 and "noisier" in warned[0]
    refused, warned = outcomes(robot, tracker, rotation_noise_deg=noisy.rotation_sigma_deg)
    assert refused == [] and warned == []


@pytest.mark.parametrize("corrupt", ["reversed", "shifted", "shuffled", "another_session"])
def test_mismatched_pose_lists_are_still_refused(corrupt):
    """Tracker lists that are not of the robot's poses, 100 noisy 12-pose sessions each: all refused."""
    robot, tracker = four_pose_sessions(vive.ViveTracker(), seed=11, n_sessions=200, n_poses=12)
    rng = np.random.default_rng(0)
    bad = {"reversed": tracker[:100, ::-1], "shifted": np.roll(tracker[:100], 1, axis=1),
           "shuffled": np.stack([t[rng.permutation(12)] for t in tracker[:100]]),
           "another_session": tracker[100:]}[corrupt]
    refused, _ = outcomes(robot[:100], bad, check_only=False)
    assert len(refused) == 100
    assert all("do not match" in m for m in refused), refused[0]


def test_degenerate_sessions_are_still_refused():
    rng = np.random.default_rng(3)
    robot, tracker = four_pose_sessions(vive.ViveTracker(), seed=5, n_sessions=1)
    with pytest.raises(CalibrationError, match="at least 3 poses"):
        calibration.calibrate(robot[0, :2], tracker[0, :2])
    about_z = se3.make_transform(se3.axis_angle_to_matrix(np.outer(rng.uniform(-1, 1, 8), [0.0, 0.0, 1.0])),
                                 rng.uniform(-0.5, 0.5, (8, 3)))
    seen, _ = vive.GAUSSIAN_TRACKER.measure(vive.DEFAULT_T_WORLD_BASE @ about_z @ vive.DEFAULT_X, rng)
    with pytest.raises(CalibrationError, match="one axis"):
        calibration.calibrate(about_z, seen)
    shifted = se3.make_transform(np.eye(3), rng.uniform(-0.5, 0.5, (6, 3)))
    with pytest.raises(CalibrationError, match="pure translations"):
        calibration.calibrate(shifted, vive.DEFAULT_T_WORLD_BASE @ shifted @ vive.DEFAULT_X)


def test_the_noise_level_must_be_a_number():
    exact = vive.synthetic_session(12, seed=0, tracker=vive.PERFECT_TRACKER)
    with pytest.raises(CalibrationError, match="rotation_noise_deg"):
        calibration.calibrate(exact.T_base_tool, exact.T_world_tracker, rotation_noise_deg=-1.0)
    with pytest.raises(CalibrationError, match="rotation_noise_deg"):
        calibration.calibrate(exact.T_base_tool, exact.T_world_tracker, rotation_noise_deg="0.2")

"""The chapter 11 checks accept correct answers and reject the stub and classic planted bugs."""

from __future__ import annotations

import numpy as np
import pytest

from irl_course.checks import ExerciseCheckFailed, ch11


# -- correct answers (written the way a learner would: loops) -----------------------------------------
def dtw_table(a, b, *, dist=lambda p, q: np.linalg.norm(p - q), combine=lambda c, best: c + best,
              diagonal=True, boundary=np.inf):
    n, m = len(a), len(b)
    R = np.full((n + 1, m + 1), boundary)
    R[0, 0] = 0.0
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            previous = [R[i - 1, j], R[i, j - 1]] + ([R[i - 1, j - 1]] if diagonal else [])
            R[i, j] = combine(dist(a[i - 1], b[j - 1]), min(previous))
    return R


def good_dtw(a, b):
    return dtw_table(a, b)[-1, -1]


def no_diagonal(a, b):
    """An unpadded table, first row and column filled by running sums, and no diagonal step."""
    n, m = len(a), len(b)
    c = np.linalg.norm(a[:, None] - b[None], axis=-1)
    D = np.zeros((n, m))
    D[:, 0], D[0, :] = np.cumsum(c[:, 0]), np.cumsum(c[0, :])
    for i in range(1, n):
        for j in range(1, m):
            D[i, j] = c[i, j] + min(D[i - 1, j], D[i, j - 1])
    return D[-1, -1]


def good_resample(traj, n_points):
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(traj, axis=0), axis=1))])
    targets = np.linspace(0.0, s[-1], n_points)
    return np.stack([np.interp(targets, s, traj[:, d]) for d in range(traj.shape[1])], axis=1)


def stub(*args, **kwargs):
    raise NotImplementedError


def test_correct_answers_pass(capsys):
    ch11.dtw_distance(good_dtw)
    ch11.resample_by_progress(good_resample)
    assert capsys.readouterr().out.count("\u2714") == 2


def test_library_answers_pass(capsys):
    from irl_course.robot import trajectory_metrics as tm
    ch11.dtw_distance(tm.dtw_distance)
    ch11.resample_by_progress(tm.resample_by_progress)
    assert capsys.readouterr().out.count("\u2714") == 2


@pytest.mark.parametrize("check", [ch11.dtw_distance, ch11.resample_by_progress])
def test_stub_says_not_implemented(check):
    with pytest.raises(ExerciseCheckFailed, match="not implemented yet"):
        check(stub)


# -- planted bugs -----------------------------------------------------------------------------
@pytest.mark.parametrize("bug, message", [
    (lambda a, b: dtw_table(a, b, dist=lambda p, q: np.sum((p - q) ** 2))[-1, -1], "squared distances"),
    (lambda a, b: dtw_table(a, b, dist=lambda p, q: np.sum(np.abs(p - q)))[-1, -1], "Manhattan"),
    (no_diagonal, "cannot step diagonally"),
    (lambda a, b: dtw_table(a, b, diagonal=False)[-1, -1], "infinite.*diagonal"),       # padded, no diagonal
    (lambda a, b: dtw_table(a, b, combine=max)[-1, -1], "Fréchet"),
    (lambda a, b: dtw_table(a, b, boundary=0.0)[-1, -1], "must be inf"),
    (lambda a, b: good_dtw(a, b) / (len(a) + len(b)), "T \\+ U"),
    (lambda a, b: dtw_table(a, b), "single number"),                                    # returns the table
    (lambda a, b: dtw_table(a, b)[1:, 1:][-1:, -1:], "single number"),                  # a (1, 1) array
    (lambda a, b: np.inf, "infinite: start the table with R\\[0, 0\\] = 0"),            # forgot R[0, 0] = 0
    (lambda a, b: np.linalg.norm(a[-1] - b[-1]) + np.linalg.norm(a[0] - b[0]), "expected"),   # ends only
    (lambda a, b: dtw_table(a, b)[-1, 1:].min(), "expected"),                           # open end in b
])
def test_dtw_bugs_are_caught(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=message):
        ch11.dtw_distance(bug)


def by_time_index(traj, n_points):
    k = np.linspace(0, len(traj) - 1, n_points)
    return np.stack([np.interp(k, np.arange(len(traj)), traj[:, d]) for d in range(traj.shape[1])], axis=1)


def by_distance_from_start(traj, n_points):
    s = np.linalg.norm(traj - traj[0], axis=1)                 # straight-line distance, not along the path
    s = np.maximum.accumulate(s)
    targets = np.linspace(0.0, s[-1], n_points)
    return np.stack([np.interp(targets, s, traj[:, d]) for d in range(traj.shape[1])], axis=1)


def fraction_of_segment(traj, n_points):
    seg = np.diff(traj, axis=0)
    length = np.linalg.norm(seg, axis=1)
    s = np.concatenate([[0.0], np.cumsum(length)])
    out = []
    for target in np.linspace(0.0, s[-1], n_points):
        k = int(np.clip(np.searchsorted(s, target) - 1, 0, len(seg) - 1))
        with np.errstate(invalid="ignore"):
            out.append(traj[k] + (target - s[k]) / length[k] * seg[k])    # 0 / 0 on a pause
    return np.array(out)



@pytest.mark.parametrize("bug, message", [
    (by_time_index, "evenly in sample number"),                                          # the thesis' slip
    (by_distance_from_start, "the right angle"),                                         # chord, not arc length
    (fraction_of_segment, "NaN"),                                                        # divides by 0 on a pause
    (lambda traj, n: good_resample(traj, n)[:-1], "shape"),                              # drops the end point
    (lambda traj, n: good_resample(traj, n)[:, 0], "shape"),                             # x only
    (lambda traj, n: good_resample(traj, n).tolist(), "numpy array"),
    (lambda traj, n: good_resample(traj[::-1], n), "expected"),                          # backwards
])
def test_resample_bugs_are_caught(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=message):
        ch11.resample_by_progress(bug)

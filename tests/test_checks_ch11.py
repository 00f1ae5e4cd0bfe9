"""The chapter 11 checks accept correct answers and reject the stub and classic planted bugs."""

from __future__ import annotations

import numpy as np
import pytest

from irl_course.checks import ExerciseCheckFailed, ch11


# -- correct answers (written the way a learner would: loops) -----------------------------------------
def good_running_min(path, viapoints):
    out = np.empty((len(path), len(viapoints)))
    for n, v in enumerate(viapoints):
        best = np.inf
        for t, p in enumerate(path):
            best = min(best, np.linalg.norm(p - v))
            out[t, n] = best
    return out


def distances(path, viapoints):
    return np.linalg.norm(path[:, None, :] - viapoints[None, :, :], axis=-1)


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
    ch11.running_min_distances(good_running_min)
    ch11.running_min_distances(lambda path, v: np.minimum.accumulate(distances(path, v), axis=0))
    ch11.dtw_distance(good_dtw)
    ch11.resample_by_progress(good_resample)
    assert capsys.readouterr().out.count("\u2714") == 4


def test_library_answers_pass(capsys):
    from irl_course.robot import trajectory_metrics as tm
    from irl_course.robot.envs.meat_hook import MeatHookTask

    def task_running_min(path, viapoints):       # the env's own distance code, viapoints as an explicit set
        return np.minimum.accumulate(MeatHookTask(viapoints).viapoint_distances(path), axis=0)

    ch11.running_min_distances(task_running_min)
    ch11.dtw_distance(tm.dtw_distance)
    ch11.resample_by_progress(tm.resample_by_progress)
    assert capsys.readouterr().out.count("\u2714") == 3


def test_running_min_check_compares_with_the_env_observations():
    """The env-replay cases hold the observations' own running minima: the path and the viapoints the
    check hands over give them back, and they are non-increasing and differ from the plain distance."""
    path, viapoints, goal, seen = ch11._replay_observations(4, 0)
    assert seen.shape == (len(path), 4)
    np.testing.assert_allclose(seen, np.minimum.accumulate(distances(path, viapoints), axis=0), atol=1e-6)
    assert np.all(np.diff(seen, axis=0) <= 1e-7)
    assert not np.allclose(seen, distances(path, viapoints), atol=1e-3)
    np.testing.assert_allclose(goal, viapoints[1] - [0.0, 0.0, 0.05])         # v_2 is 5 cm above the hook tip


@pytest.mark.parametrize("check", [ch11.running_min_distances, ch11.dtw_distance, ch11.resample_by_progress])
def test_stub_says_not_implemented(check):
    with pytest.raises(ExerciseCheckFailed, match="not implemented yet"):
        check(stub)


# -- planted bugs -----------------------------------------------------------------------------
def to_the_goal(path, viapoints):
    from irl_course.robot.envs.meat_hook import GOAL
    d_g = np.linalg.norm(path - GOAL, axis=1)
    return np.repeat(np.minimum.accumulate(d_g)[:, None], len(viapoints), axis=1)


@pytest.mark.parametrize("bug, message", [
    (distances, "distance at step t only"),                                              # no running minimum
    (lambda p, v: np.tile(distances(p, v).min(axis=0), (len(p), 1)), "future steps included"),   # min over all t
    (lambda p, v: np.minimum.accumulate(distances(p, v)[::-1], axis=0)[::-1], "s >= t"),          # min over the future
    (lambda p, v: np.minimum.accumulate(distances(p, v) ** 2, axis=0), "squared distances"),
    (lambda p, v: np.minimum.accumulate(((p[:, None] - v[None]) ** 2).sum(-1), axis=0), "squared distances"),
    (lambda p, v: np.minimum.accumulate(distances(p, v), axis=0).T, "transposed"),                # (N, T)
    (to_the_goal, "distance to the goal G"),                                             # d_g in every column
    (lambda p, v: np.repeat(np.linalg.norm(p - p[-1], axis=1)[:, None], len(v), axis=1),
     "distance to the goal G"),                                                          # the path's end as the goal
    (lambda p, v: np.minimum.accumulate(np.linalg.norm(p - p[-1], axis=1)), "distance to the goal"),   # shape (T,)
    (lambda p, v: distances(p, v).min(axis=0), "one row only"),                          # the final minimum only
    (lambda p, v: np.minimum.accumulate(np.abs(p[:, None] - v[None]), axis=0), "difference vectors"),  # (T, N, 3)
    (lambda p, v: np.minimum.accumulate(distances(p, v), axis=0).astype(int), "floating-point"),
    (lambda p, v: np.minimum.accumulate(distances(p, v), axis=0).tolist(), "numpy array"),
    (lambda p, v: np.repeat(np.minimum.accumulate(distances(p, v[:1]), axis=0), len(v), axis=1),
     "columns are the same"),                                                            # first viapoint only
    (lambda p, v: np.maximum.accumulate(distances(p, v), axis=0), "never goes up"),
])
def test_running_min_bugs_are_caught(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=message):
        ch11.running_min_distances(bug)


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

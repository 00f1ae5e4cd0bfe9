"""Trajectory metrics: hand-worked cases, an independent implementation, brute force, bad input, and the
time-alignment fix of thesis §8.2 (Fig. 8.14) on demonstrations with different speeds and start offsets."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from irl_course.robot import trajectory_metrics as tm

SEEDS = [0, 1, 2, 3, 4]


def col(*xs) -> np.ndarray:
    """A 1-D series as a (T, 1) trajectory."""
    return np.array(xs, dtype=float)[:, None]


# -- hand-worked cases -----------------------------------------------------------------------------
def test_dtw_hand_worked_1d():
    # a = 0, 2, 4 and b = 0, 4. Cost |a_i - b_j|: rows a, columns b: [[0, 4], [2, 2], [4, 0]].
    # R(0,0) = 0; R(0,1) = 4; R(1,0) = 2; R(1,1) = 2 + min(4, 2, 0) = 2; R(2,0) = 6;
    # R(2,1) = 0 + min(R(1,1), R(2,0), R(1,0)) = 0 + 2 = 2. The middle point 2 is 2 from either end of b.
    assert tm.dtw_distance(col(0, 2, 4), col(0, 4)) == pytest.approx(2.0)
    # with squared costs it would be 4; without the diagonal step 0 + 2 + 2 + 0 = 4 as well
    assert tm.discrete_frechet(col(0, 2, 4), col(0, 4)) == pytest.approx(2.0)


def test_dtw_and_frechet_hand_worked_2d():
    # a = (0,0), (3,4), (6,8); b = (0,0), (6,8). Pairs (0,0)-(0,0): 0, (3,4)-either end: 5, (6,8)-(6,8): 0.
    # DTW = 0 + 5 + 0 = 5. (Squared distances would give 25, Manhattan 7, and without the diagonal step the
    # best path is (0,0) (1,0) (1,1) (2,1): 0 + 5 + 5 + 0 = 10.)
    a = np.array([[0.0, 0.0], [3.0, 4.0], [6.0, 8.0]])
    b = np.array([[0.0, 0.0], [6.0, 8.0]])
    assert tm.dtw_distance(a, b) == pytest.approx(5.0)
    assert tm.discrete_frechet(a, b) == pytest.approx(5.0)
    total, path = tm.dtw_path(a, b)
    assert total == pytest.approx(5.0) and len(path) == 3
    assert tm.dtw_distance(a, b, per_step=True) == pytest.approx(5.0 / 3)


def test_dtw_sums_where_frechet_takes_the_worst_pair():
    # a = 0, 1, 2, 3 and b = 0, 3: the best matching is 0-0, 1-0, 2-3, 3-3 with distances 0, 1, 1, 0.
    # DTW adds them: 2. Fréchet takes the largest: 1 (no matching does better, 1 is 1 from both ends of b).
    a, b = col(0, 1, 2, 3), col(0, 3)
    assert tm.dtw_distance(a, b) == pytest.approx(2.0)
    assert tm.discrete_frechet(a, b) == pytest.approx(1.0)


def test_a_pause_costs_nothing():
    # b = 0, 1, 2 and a the same with the middle point held for three samples: every pair matches exactly
    assert tm.dtw_distance(col(0, 1, 1, 1, 2), col(0, 1, 2)) == 0.0
    assert tm.discrete_frechet(col(0, 1, 1, 1, 2), col(0, 1, 2)) == 0.0


def test_single_points():
    assert tm.dtw_distance([[0.0, 0.0]], [[3.0, 4.0]]) == pytest.approx(5.0)
    # one point against three: it is matched to each of them, 1 + 0 + 1
    assert tm.dtw_distance(col(1), col(0, 1, 2)) == pytest.approx(2.0)
    assert tm.discrete_frechet(col(1), col(0, 1, 2)) == pytest.approx(1.0)


def parallel_lines(offsets, T=6):
    x = np.linspace(0.0, 1.0, T)
    return [np.stack([x, np.full(T, y), np.zeros(T)], axis=1) for y in offsets]


def test_nearest_demo_hand_worked():
    # lines at y = 0.3, 0.1, 0.2 and a trajectory at y = 0 sampled alike: every matched pair is at least the
    # offset apart, and the diagonal matching achieves it, so DTW = T * offset and Fréchet = offset
    traj = parallel_lines([0.0])[0]
    demos = parallel_lines([0.3, 0.1, 0.2])
    d, k = tm.nearest_demo(traj, demos)
    assert (k, d) == (1, pytest.approx(0.6))
    assert tm.nearest_demo(traj, demos, metric="frechet") == (pytest.approx(0.1), 1)
    custom = tm.nearest_demo(traj, demos, metric=lambda a, b: abs(b[-1, 1] - a[-1, 1] - 0.2))
    assert custom.index == 2 and custom.distance == pytest.approx(0.0)


def test_human_spread_hand_worked():
    # offsets 0, 0.1, 0.3 with T = 6: pair DTWs 0.6, 1.8, 1.2
    spread = tm.human_spread(parallel_lines([0.0, 0.1, 0.3]))
    np.testing.assert_allclose(spread.matrix, [[0, 0.6, 1.8], [0.6, 0, 1.2], [1.8, 1.2, 0]], atol=1e-12)
    assert (spread.mean, spread.min, spread.max) == (pytest.approx(1.2), pytest.approx(0.6), pytest.approx(1.8))
    np.testing.assert_allclose(spread.nearest, [0.6, 0.6, 1.2])
    frechet = tm.human_spread(parallel_lines([0.0, 0.1, 0.3]), "frechet")
    assert frechet.metric == "frechet" and frechet.max == pytest.approx(0.3)
    assert set(spread.as_dict()) == {"metric", "mean", "min", "max", "nearest", "matrix"}


def test_final_distance_path_length_and_jerk_hand_worked():
    assert tm.final_distance([[5.0, 5.0, 5.0], [1.0, 2.0, 2.0]], [0.0, 0.0, 0.0]) == pytest.approx(3.0)
    # (0,0) -> (3,4) -> (3,0): 5 + 4
    assert tm.path_length([[0.0, 0.0], [3.0, 4.0], [3.0, 0.0]]) == pytest.approx(9.0)
    assert tm.path_length([[1.0, 2.0]]) == 0.0
    # p(t) = (t^3, 0, 2 t^3) has jerk (6, 0, 12) everywhere; the third difference of a cubic is exact:
    # |j|^2 = 36 + 144 = 180 m^2/s^6
    t = np.arange(8) * 0.5
    cubic = np.stack([t**3, 0 * t, 2 * t**3], axis=1)
    assert tm.mean_squared_jerk(cubic, dt=0.5) == pytest.approx(180.0)
    quadratic = np.stack([t**2, t, 1 + 0 * t], axis=1)
    assert tm.mean_squared_jerk(quadratic, dt=0.5) == pytest.approx(0.0, abs=1e-9)
    # units: the same motion in millimetres is 10^6 times larger (m^2 -> mm^2)
    assert tm.mean_squared_jerk(1000 * cubic, dt=0.5) == pytest.approx(180.0e6)


def test_min_distance_to_point_hand_worked():
    seg = [[0.0, 0.0], [2.0, 0.0]]
    assert tm.min_distance_to_point(seg, [1.0, 1.0]) == pytest.approx(1.0)             # foot of the perpendicular
    assert tm.min_distance_to_point(seg, [1.0, 1.0], between_points=False) == pytest.approx(np.sqrt(2))
    assert tm.min_distance_to_point(seg, [3.0, 0.0]) == pytest.approx(1.0)             # beyond the end
    assert tm.min_distance_to_point([[0.0, 0.0], [0.0, 0.0], [2.0, 0.0]], [1.0, -0.5]) == pytest.approx(0.5)
    assert tm.min_distance_to_point([[1.0, 1.0]], [1.0, 2.0]) == pytest.approx(1.0)


def test_resample_by_arclength_hand_worked():
    L = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])                  # length 2, a right angle at (1, 0)
    np.testing.assert_allclose(tm.resample_by_arclength(L, 0.4),
                               [[0, 0], [0.4, 0], [0.8, 0], [1, 0.2], [1, 0.6], [1, 1]], atol=1e-12)
    # 0.7 does not divide 2: ceil(2 / 0.7) = 3 equal steps of 2/3, the end kept
    np.testing.assert_allclose(tm.resample_by_arclength(L, 0.7), [[0, 0], [2 / 3, 0], [1, 1 / 3], [1, 1]], atol=1e-12)
    # step 1 divides the length exactly: no duplicate end point
    np.testing.assert_allclose(tm.resample_by_arclength(L, 1.0), L, atol=1e-12)
    np.testing.assert_allclose(tm.resample_by_arclength([[2.0, 3.0], [2.0, 3.0]], 0.1), [[2.0, 3.0]])


@pytest.mark.parametrize("seed", SEEDS)
def test_resample_by_arclength_fits_the_action_bound(seed):
    rng = np.random.default_rng(seed)
    raw = np.cumsum(rng.normal(0, 0.015, (60, 3)), axis=0)
    raw[10:15] = raw[10]                                                   # a pause
    out = tm.resample_by_arclength(raw, 0.02)
    steps = np.linalg.norm(np.diff(out, axis=0), axis=1)
    assert np.all(steps <= 0.02 + 1e-12) and np.all(steps > 0)
    np.testing.assert_allclose(out[[0, -1]], raw[[0, -1]])
    assert len(out) == int(np.ceil(tm.path_length(raw) / 0.02)) + 1


@pytest.mark.parametrize("length", [0.1001, 0.10019, 0.1, 0.0999, 0.3, 1.2, 1.2001, 0.021, 0.0201, 0.02, 0.005])
def test_resample_by_arclength_steps_are_equal_and_never_longer_than_step(length):
    """Review finding: a remainder under 1 % of a step used to be merged into the last step, so a straight
    0.1001 m line ended with a 0.0201 m step, which the demonstration validators refuse."""
    line = np.array([[0.0, 0.0, 0.0], [length, 0.0, 0.0]])
    out = tm.resample_by_arclength(line, 0.02)
    steps = np.linalg.norm(np.diff(out, axis=0), axis=1)
    assert steps.max() <= 0.02 * (1 + 1e-12)                              # up to rounding, never 1 % over
    np.testing.assert_allclose(steps, length / len(steps), rtol=1e-12)    # all equal
    assert len(steps) == max(1, round(np.ceil(length / 0.02 - 1e-9)))    # as few as fit the bound
    np.testing.assert_allclose(out[[0, -1]], line, atol=1e-15)


def test_distances_to_path_is_min_distance_to_point_for_many_points():
    path = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]])
    pts = np.array([[0.5, 0.3, 0.0], [1.2, 0.5, 0.0], [-0.1, 0.0, 0.4], [1.0, 1.0, 0.0]])
    np.testing.assert_allclose(tm.distances_to_path(path, pts), [0.3, 0.2, np.hypot(0.1, 0.4), 0.0], atol=1e-15)
    np.testing.assert_allclose(tm.distances_to_path(path, pts, between_points=False),
                               [np.hypot(0.5, 0.3), np.hypot(0.2, 0.5), np.hypot(0.1, 0.4), 0.0], atol=1e-15)
    rng = np.random.default_rng(0)
    walk, many = np.cumsum(rng.normal(size=(20, 3)), axis=0), rng.normal(size=(30, 3))
    walk[5:8] = walk[5]                                                  # zero-length segments
    for between in (True, False):
        one_by_one = [tm.min_distance_to_point(walk, q, between_points=between) for q in many]
        np.testing.assert_allclose(tm.distances_to_path(walk, many, between_points=between), one_by_one, atol=1e-12)
    assert tm.distances_to_path([[1.0, 1.0]], [[1.0, 2.0], [4.0, 5.0]]).tolist() == [1.0, 5.0]
    assert tm.distances_to_path(path, np.zeros((0, 3))).shape == (0,)
    with pytest.raises(ValueError, match=r"points must have shape \(n, 3\)"):
        tm.distances_to_path(path, pts[:, :2])


def test_resample_by_progress_ignores_speed_and_pauses():
    # straight line sampled unevenly and with a pause: 3 points at 0, 1/2 and all of the length
    uneven = [[0.0, 0.0], [0.0, 0.0], [0.1, 0.0], [0.2, 0.0], [1.0, 0.0]]
    np.testing.assert_allclose(tm.resample_by_progress(uneven, 3), [[0, 0], [0.5, 0], [1, 0]], atol=1e-12)
    L = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]
    np.testing.assert_allclose(tm.resample_by_progress(L, 5),
                               [[0, 0], [0.5, 0], [1, 0], [1, 0.5], [1, 1]], atol=1e-12)
    np.testing.assert_allclose(tm.resample_by_progress([[1.0, 1.0]] * 3, 4), np.ones((4, 2)))


def test_clip_or_pad_and_the_time_index_average():
    np.testing.assert_array_equal(tm.clip_or_pad(col(0, 1, 2, 3), 2), col(0, 1))
    np.testing.assert_array_equal(tm.clip_or_pad(col(0, 2), 4), col(0, 2, 2, 2))
    # 0, 1, 2 and 0, 2 (padded to 0, 2, 2): the mean at each time step is 0, 1.5, 2
    np.testing.assert_allclose(tm.average_trajectory([col(0, 1, 2), col(0, 2)], None, 3), col(0, 1.5, 2))
    np.testing.assert_allclose(tm.average_trajectory([col(0, 1, 2), col(0, 2)], "arclength", 3), col(0, 1, 2))
    # DTW (DBA) matches the held 1 of 0, 1, 1, 2 to the 1 of the reference 0, 1, 2: the mean is 0, 1, 2
    np.testing.assert_allclose(tm.average_trajectory([col(0, 1, 2), col(0, 1, 1, 2)], "dtw", 3), col(0, 1, 2))
    np.testing.assert_allclose(tm.average_trajectory([col(0, 1, 2), col(0, 1, 1, 2)], None, 3), col(0, 1, 1.5))


# -- against an independent implementation and against brute force ------------------------------------
def random_pair(rng, max_len=25, dim=3):
    return (rng.normal(size=(int(rng.integers(1, max_len)), dim)),
            rng.normal(size=(int(rng.integers(1, max_len)), dim)))


@pytest.mark.parametrize("seed", SEEDS)
def test_against_similaritymeasures(seed):
    sm = pytest.importorskip("similaritymeasures")
    rng = np.random.default_rng(seed)
    for dim in (1, 2, 3):
        a, b = random_pair(rng, dim=dim)
        assert tm.dtw_distance(a, b) == pytest.approx(sm.dtw(a, b)[0], rel=1e-12)
        assert tm.discrete_frechet(a, b) == pytest.approx(sm.frechet_dist(a, b), rel=1e-12)


def test_pairwise_distances_match_scipy():
    from scipy.spatial.distance import cdist
    rng = np.random.default_rng(7)
    a, b = random_pair(rng)
    np.testing.assert_allclose(tm.pairwise_distances(a, b), cdist(a, b), rtol=1e-12, atol=1e-15)


def warping_paths(n, m):
    """Every monotone path from (0, 0) to (n-1, m-1) with steps (1, 0), (0, 1), (1, 1): the definition."""
    def extend(path):
        i, j = path[-1]
        if (i, j) == (n - 1, m - 1):
            yield path
            return
        for di, dj in ((1, 0), (0, 1), (1, 1)):
            if i + di < n and j + dj < m:
                yield from extend(path + [(i + di, j + dj)])
    return list(extend([(0, 0)]))


@pytest.mark.parametrize("seed", SEEDS)
def test_against_brute_force_over_all_warping_paths(seed):
    rng = np.random.default_rng(100 + seed)
    for n, m in itertools.product([1, 2, 4], [1, 3, 5]):
        a, b = rng.normal(size=(n, 2)), rng.normal(size=(m, 2))
        cost = np.linalg.norm(a[:, None] - b[None], axis=-1)
        paths = warping_paths(n, m)
        sums = [sum(cost[i, j] for i, j in p) for p in paths]
        worst = [max(cost[i, j] for i, j in p) for p in paths]
        assert tm.dtw_distance(a, b) == pytest.approx(min(sums), rel=1e-12)
        assert tm.discrete_frechet(a, b) == pytest.approx(min(worst), rel=1e-12)


@pytest.mark.parametrize("seed", SEEDS)
def test_dtw_path_is_a_valid_optimal_warping_path(seed):
    rng = np.random.default_rng(seed)
    a, b = random_pair(rng, max_len=40)
    total, path = tm.dtw_path(a, b)
    assert path.shape[1] == 2 and max(len(a), len(b)) <= len(path) <= len(a) + len(b) - 1
    assert tuple(path[0]) == (0, 0) and tuple(path[-1]) == (len(a) - 1, len(b) - 1)
    assert {tuple(s) for s in np.diff(path, axis=0)} <= {(1, 0), (0, 1), (1, 1)}
    assert np.linalg.norm(a[path[:, 0]] - b[path[:, 1]], axis=1).sum() == pytest.approx(total, rel=1e-12)
    assert tm.dtw_distance(a, b) == pytest.approx(total, rel=1e-12)
    assert tm.dtw_distance(a, b, per_step=True) == pytest.approx(total / len(path))
    assert tm.dtw_distance(b, a) == pytest.approx(total, rel=1e-12)            # symmetric
    assert tm.discrete_frechet(b, a) == pytest.approx(tm.discrete_frechet(a, b), rel=1e-12)
    assert tm.discrete_frechet(a, b) <= tm.dtw_distance(a, b) + 1e-12            # max <= sum


# -- bad input -------------------------------------------------------------------------------------
GOOD = np.zeros((5, 3))


@pytest.mark.parametrize("call, message", [
    (lambda: tm.dtw_distance(np.zeros(5), GOOD), r"shape \(T, D\).*x\[:, None\]"),
    (lambda: tm.dtw_distance(np.zeros((2, 2, 2)), GOOD), r"shape \(T, D\)"),
    (lambda: tm.dtw_distance(np.zeros((0, 3)), GOOD), "at least 1 point"),
    (lambda: tm.dtw_distance(np.zeros((3, 0)), GOOD), "D = 0"),
    (lambda: tm.discrete_frechet(GOOD, np.zeros((4, 2))), "same number of coordinates D, got 3 and 2"),
    (lambda: tm.dtw_distance(np.array([[0.0, np.nan, 0.0]]), GOOD), "NaN or infinite.*point 0"),
    (lambda: tm.path_length([[0, 0], [np.inf, 0]]), "NaN or infinite.*point 1"),
    (lambda: tm.dtw_distance([["a", "b"]], GOOD), "array of numbers"),
    (lambda: tm.mean_squared_jerk(np.zeros((3, 3)), 0.1), "at least 4 point"),
    (lambda: tm.mean_squared_jerk(GOOD, 0.0), "dt must be a positive"),
    (lambda: tm.mean_squared_jerk(GOOD, np.nan), "dt must be a positive"),
    (lambda: tm.final_distance(GOOD, [0.0, 0.0]), r"goal must have shape \(3,\)"),
    (lambda: tm.final_distance(GOOD, [0.0, np.nan, 0.0]), "goal contains NaN"),
    (lambda: tm.min_distance_to_point(GOOD, [[0.0, 0.0, 0.0]]), r"p must have shape \(3,\)"),
    (lambda: tm.resample_by_arclength(GOOD, 0.0), "step must be a positive"),
    (lambda: tm.resample_by_progress(GOOD, 1), "n_points must be an integer >= 2"),
    (lambda: tm.resample_by_progress(GOOD, 2.5), "n_points must be an integer"),
    (lambda: tm.nearest_demo(GOOD, []), "at least 1 demonstration"),
    (lambda: tm.nearest_demo(GOOD, [np.zeros((4, 2))]), "traj and demos"),
    (lambda: tm.nearest_demo(GOOD, [GOOD], metric="euclid"), "unknown metric 'euclid'"),
    (lambda: tm.nearest_demo(GOOD, GOOD), "wrap a single demonstration in a list"),
    (lambda: tm.human_spread([GOOD]), "at least 2 demonstration"),
    (lambda: tm.human_spread([GOOD, np.zeros((5, 2))]), r"demos\[0\] and demos\[1\]"),
    (lambda: tm.human_spread([GOOD, np.full((5, 3), np.nan)]), r"demos\[1\] contains NaN"),
    (lambda: tm.average_trajectory([GOOD], "time"), "align must be None, 'arclength' or 'dtw'"),
    (lambda: tm.average_trajectory([GOOD], None, 0), "n_points must be an integer >= 2"),
    (lambda: tm.average_trajectory([GOOD], "dtw", iterations=0), "iterations must be an integer >= 1"),
])
def test_bad_input_gets_a_clear_error(call, message):
    with pytest.raises(ValueError, match=message):
        call()


# -- the time-alignment fix (thesis §8.2, Fig. 8.14) -----------------------------------------------
GOAL, LIFT = np.array([0.6, 0.0, 0.0]), 0.25
VIAPOINT = np.array([0.3, 0.0, LIFT])      # the top of the lift, half-way: every demonstration passes through it


def demos_with_different_speeds(seed: int, n: int = 10) -> list[np.ndarray]:
    """n demonstrations of one lifting path (0, 0, 0) -> apex VIAPOINT -> GOAL, sampled at one rate.

    Each starts within about 1 cm of the origin (the piece lies a little elsewhere each time), waits 0-15
    samples before moving (a reaction time: a start offset in time), takes 30-70 samples (speed) with its
    peak speed early or late (minimum-jerk progress of tau^gamma, gamma in [0.6, 1.6]).
    """
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        start = np.r_[rng.normal(0.0, 0.01, 2), 0.0]
        tau = np.linspace(0.0, 1.0, int(rng.integers(30, 71))) ** rng.uniform(0.6, 1.6)
        s = np.r_[np.zeros(int(rng.integers(0, 16))), 10 * tau**3 - 15 * tau**4 + 6 * tau**5]
        out.append(start + np.outer(s, GOAL - start) + np.outer(np.sin(np.pi * s), [0.0, 0.0, LIFT]))
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_alignment_brings_the_average_back_to_the_viapoint(seed):
    demos = demos_with_different_speeds(seed)
    each = [tm.min_distance_to_point(d, VIAPOINT) for d in demos]
    assert max(each) < 0.02                                  # every demonstration passes within 2 cm of it
    before = tm.min_distance_to_point(tm.average_trajectory(demos, None), VIAPOINT)
    by_arclength = tm.min_distance_to_point(tm.average_trajectory(demos, "arclength"), VIAPOINT)
    by_dtw = tm.min_distance_to_point(tm.average_trajectory(demos, "dtw"), VIAPOINT)
    assert before > 0.025                                    # the time-index average cuts under the apex
    assert by_arclength < 0.005 and by_dtw < 0.005
    assert by_arclength < before / 5 and by_dtw < before / 5
    # and the aligned average is itself a demonstration-like path: near the nearest demonstration
    aligned = tm.average_trajectory(demos, "arclength")
    spread = tm.human_spread([tm.resample_by_progress(d, 75) for d in demos], "frechet")
    assert tm.nearest_demo(aligned, [tm.resample_by_progress(d, 75) for d in demos], "frechet").distance \
        <= spread.max

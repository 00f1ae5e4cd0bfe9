"""Checks for exercises/11_capstone_meat_hook.ipynb.

Hand-solved cases for DTW (exercise 11.2). Trajectories are (T, D) arrays; the DTW distance is the smallest
*sum* of Euclidean distances |a_i - b_j| over a monotone matching with steps (1, 0), (0, 1), (1, 1) that pairs
the first points with each other and the last points with each other.

* a = (0, 0), (3, 4), (6, 8) and b = (0, 0), (6, 8): the ends match at 0 and the middle point is 5 from either
  end of b, so DTW = 5. The classic slips give other numbers on this case: squared distances 25, Manhattan
  distances 7, no diagonal step 10 (the best path left is (0,0) (1,0) (1,1) (2,1): 0 + 5 + 5 + 0), and a
  per-pair mean 5 / 3.
* a = 0, 1, 2, 3 and b = 0, 3 (one coordinate): the matching 0-0, 1-0, 2-3, 3-3 costs 0 + 1 + 1 + 0 = 2. Taking
  the worst pair instead of the sum (that is the Fréchet distance) gives 1.
* a = 0, 10 and b = 10: both points of a must be matched to the one point of b, 10 + 0 = 10. A table whose
  row 0 and column 0 are 0 instead of infinite (only the corner R[0, 0] should be 0) lets the first point of a
  go unmatched and returns 0.
* a pause costs nothing: 0, 1, 1, 1, 2 against 0, 1, 2 is 0.

Hand-solved cases for resampling by arc length (exercise 11.3):

* the straight line (0,0) (0.1,0) (0.2,0) (1,0) has length 1; three points at 0, 1/2 and 1 of it are (0,0),
  (0.5,0), (1,0). Resampling by sample number instead (index 1.5 of 0..3) gives (0.15, 0) in the middle;
* the right angle (0,0) (1,0) (1,1) has length 2; five points are (0,0) (0.5,0) (1,0) (1,0.5) (1,1);
* with a pause, (0,0) (0,0) (0,0) (1,0) (2,0), three points are (0,0) (1,0) (2,0) and nothing is NaN.
"""

from __future__ import annotations

import numpy as np

from irl_course.checks import call, expect_array, expect_scalar, fail, passed
from irl_course.robot import trajectory_metrics as tm


def _col(*xs) -> np.ndarray:
    return np.array(xs, dtype=float)[:, None]


def _number(ex: str, what: str, got) -> float:
    """``got`` as a float if it is one finite number, else a failure that says what it is."""
    if isinstance(got, (bool, np.bool_)) or not (isinstance(got, (int, float, np.integer, np.floating))
                                                 or (isinstance(got, np.ndarray) and got.shape == ())):
        shape = f" of shape {got.shape}" if isinstance(got, np.ndarray) else ""
        fail(ex, f"{what} should be a single number (the last cell of your table), but it is "
                 f"{type(got).__name__}{shape}")
    value = float(got)
    if np.isinf(value):
        fail(ex, f"{what} is infinite: start the table with R[0, 0] = 0 (the first points are matched for free "
                 "before any cost) and inf everywhere else on row 0 and column 0, and let the minimum include "
                 "the diagonal R[i-1, j-1], the only way out of R[0, 0] into R[1, 1]")
    if np.isnan(value):
        fail(ex, f"{what} is NaN")
    return value


def dtw_distance(fn) -> None:
    """Exercise 11.2: ``fn(a, b)`` returns the DTW distance of the point sequences a (T, D) and b (U, D)."""
    ex = "Exercise 11.2 (DTW distance)"
    a = np.array([[0.0, 0.0], [3.0, 4.0], [6.0, 8.0]])
    b = np.array([[0.0, 0.0], [6.0, 8.0]])
    got = _number(ex, "dtw_distance(a, b) for the hand-solved 2-D case", call(ex, fn, a.copy(), b.copy()))
    slips = [(25.0, "you added squared distances; DTW here adds the Euclidean distances |a_i - b_j| themselves"),
             (7.0, "you used Manhattan distances |dx| + |dy|; use the Euclidean norm, np.linalg.norm(a[i] - b[j])"),
             (10.0, "your path cannot step diagonally: the minimum must include R[i-1, j-1], which advances in "
                    "both sequences at once"),
             (5.0 / 3, "you divided by the path length (3 pairs); return the plain sum of the matched distances"),
             (1.0, "you divided by T + U; return the plain sum of the matched distances")]
    for value, hint in slips:
        if abs(got - value) < 1e-9:
            fail(ex, f"a = (0,0), (3,4), (6,8), b = (0,0), (6,8): expected 5, got {got:.6g}: {hint}")
    expect_scalar(ex, "a = (0,0), (3,4), (6,8), b = (0,0), (6,8)", got, 5.0, atol=1e-9)
    n_cases = 1

    got = _number(ex, "dtw_distance for 0, 1, 2, 3 against 0, 3", call(ex, fn, _col(0, 1, 2, 3), _col(0, 3)))
    if abs(got - 1.0) < 1e-9:
        fail(ex, "0, 1, 2, 3 against 0, 3: expected 0 + 1 + 1 + 0 = 2, got 1, the largest matched distance. "
                 "That is the Fréchet distance (combine with max); DTW adds the cost of each cell: "
                 "R[i, j] = cost + min(...)")
    expect_scalar(ex, "0, 1, 2, 3 against 0, 3 (in one coordinate)", got, 2.0, atol=1e-9)

    got = _number(ex, "dtw_distance for 0, 10 against 10", call(ex, fn, _col(0, 10), _col(10)))
    if abs(got) < 1e-9:
        fail(ex, "0, 10 against 10: expected 10 (both points of a are matched to the single point of b), got 0. "
                 "Only the corner R[0, 0] of the table starts at 0; the rest of row 0 and column 0 must be inf, "
                 "or the first points can be skipped")
    expect_scalar(ex, "0, 10 against 10", got, 10.0, atol=1e-9)

    got = _number(ex, "dtw_distance for a pause", call(ex, fn, _col(0, 1, 1, 1, 2), _col(0, 1, 2)))
    expect_scalar(ex, "0, 1, 1, 1, 2 against 0, 1, 2 (a pause costs nothing)", got, 0.0, atol=1e-9)
    n_cases += 3

    rng = np.random.default_rng(112)
    for T, U in [(1, 4), (6, 6), (9, 5), (15, 22)]:
        a, b = rng.normal(size=(T, 3)), rng.normal(size=(U, 3))
        got = _number(ex, f"dtw_distance for random sequences of {T} and {U} points", call(ex, fn, a.copy(), b.copy()))
        expected = tm.dtw_distance(a, b)
        if abs(got - expected) > 1e-9:
            fail(ex, f"random 3-D sequences of {T} and {U} points: expected {expected:.6g}, got {got:.6g}. The "
                     "answer is the last cell R[T, U]: both sequences matched from their first to their last point")
        n_cases += 1
    passed(ex, n_cases)


def _by_time_index(traj: np.ndarray, n_points: int) -> np.ndarray:
    """The classic slip: evenly spaced *sample numbers*, not evenly spaced distances."""
    k = np.linspace(0, len(traj) - 1, n_points)
    return np.stack([np.interp(k, np.arange(len(traj)), traj[:, d]) for d in range(traj.shape[1])], axis=1)


def resample_by_progress(fn) -> None:
    """Exercise 11.3: ``fn(traj, n_points)`` returns n_points points evenly spaced along the path of traj (T, D)."""
    ex = "Exercise 11.3 (resampling by arc length)"
    cases = [
        (np.array([[0.0, 0.0], [0.1, 0.0], [0.2, 0.0], [1.0, 0.0]]), 3, np.array([[0.0, 0.0], [0.5, 0.0], [1.0, 0.0]]),
         "the unevenly sampled line (0,0) (0.1,0) (0.2,0) (1,0)"),
        (np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]), 5,
         np.array([[0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [1.0, 0.5], [1.0, 1.0]]), "the right angle (0,0) (1,0) (1,1)"),
        (np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]), 3,
         np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]), "a pause then a line, (0,0) (0,0) (0,0) (1,0) (2,0)"),
    ]
    rng = np.random.default_rng(113)
    for n_points in (7, 40):
        walk = np.cumsum(rng.normal(0.0, 0.02, (25, 3)) * rng.uniform(0.1, 2.0, (25, 1)), axis=0)
        cases.append((walk, n_points, tm.resample_by_progress(walk, n_points),
                      f"a random 3-D path of 25 samples into {n_points} points"))
    for traj, n_points, expected, label in cases:
        got = call(ex, fn, traj.copy(), n_points)
        if isinstance(got, np.ndarray) and got.shape == expected.shape:
            if not np.all(np.isfinite(got)):
                fail(ex, f"{label}: the result contains NaN. A pause is a segment of length 0: do not divide "
                         "by a segment's length (np.interp on the cumulative length needs no division)")
            by_index = _by_time_index(traj, n_points)
            if np.allclose(got, by_index, atol=1e-9) and not np.allclose(expected, by_index, atol=1e-9):
                fail(ex, f"{label}: you spaced the points evenly in sample number (time), which is what the "
                         "thesis' average did. Space them evenly in distance travelled: the cumulative length "
                         "s_t along the path, then np.interp(np.linspace(0, s_T, n_points), s_t, x)")
        expect_array(ex, f"the resampled points for {label}", got, expected, atol=1e-9)
    passed(ex, len(cases))

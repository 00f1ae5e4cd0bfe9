"""Checks for exercises/11_capstone_meat_hook.ipynb.

A hand-solved case for the running-minimum viapoint distances (exercise 11.1, thesis Table 8.2). The path
P = (0,0,0), (3,0,0), (3,4,0), (0,4,0) and the viapoints v_1 = (3,4,0), v_2 = (0,4,3):

* distances to v_1 along the path are 5, 4, 0, 3; their running minimum is 5, 4, 0, 0 (the path has been
  through v_1, and moving away does not undo that). Without the running minimum the last row would say 3;
  a minimum over the whole path would say 0 already at t = 0, before the path has moved;
* distances to v_2 are 5, sqrt(34), sqrt(18), 3; the running minimum is 5, 5, sqrt(18), 3;
* so the answer, one row per step and one column per viapoint, is [[5, 5], [4, 5], [0, sqrt 18], [0, 3]].
  Squared distances give [[25, 25], [16, 25], [0, 18], [0, 9]].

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


# -- exercise 11.1: the running-minimum viapoint distances ---------------------------------------------
def _distances(path: np.ndarray, points: np.ndarray) -> np.ndarray:
    """||P_t - q_n|| for every step t and point n, (T, N), by a plain loop (independent of the library)."""
    return np.array([[np.sqrt(np.sum((p - q) ** 2)) for q in points] for p in path])


def _slips_of_running_min(path: np.ndarray, viapoints: np.ndarray, goals) -> list[tuple[np.ndarray, str]]:
    """The classic wrong answers for one case, each with the hint that explains it."""
    d = _distances(path, viapoints)
    run = np.minimum.accumulate(d, axis=0)
    T, N = d.shape
    slips = [
        (d, "this is the distance at step t only, ||P_t - v_n||. The feature is the smallest distance *so far*: "
            "row t is the minimum over s <= t, so once the path has passed a viapoint its column stays low "
            "(np.minimum.accumulate(d, axis=0))"),
        (np.broadcast_to(d.min(axis=0), (T, N)),
         "every row is the minimum over the whole path, future steps included, so row 0 already knows where "
         "the path will go. Take the minimum over s <= t only: np.minimum.accumulate(d, axis=0), not d.min(axis=0)"),
        (np.minimum.accumulate(d[::-1], axis=0)[::-1],
         "row t is the minimum over the steps s >= t (the future), not s <= t (the past): accumulate from the "
         "first step forward, without reversing the path"),
        (run ** 2, "these are squared distances; the feature is the Euclidean distance itself (take the square "
                   "root, or use np.linalg.norm(..., axis=-1))"),
        (d ** 2, "these are squared distances at step t only; the feature is the running minimum of the Euclidean "
                 "distances, np.minimum.accumulate(np.linalg.norm(...), axis=0)"),
    ]
    for goal in goals:
        g = _distances(path, np.asarray(goal, dtype=float)[None])
        for wrong in (g, np.minimum.accumulate(g, axis=0)):
            slips.append((np.broadcast_to(wrong, (T, N)),
                          "every column is the distance to the goal G (the observation's d_g, Table 8.2), not to a "
                          "viapoint. Column n is the distance to viapoint v_n = viapoints[n]"))
    return slips


def _expect_running_min(ex: str, label: str, got, path: np.ndarray, viapoints: np.ndarray, expected: np.ndarray,
                        goals, atol: float) -> None:
    T, N = expected.shape
    if not isinstance(got, np.ndarray):
        fail(ex, f"{label}: the answer should be a numpy array of shape (T, N) = ({T}, {N}), but it is "
                 f"{type(got).__name__}")
    if got.shape != (T, N):
        if got.shape == (N, T):
            hint = ("it is transposed: row t must be the step, column n the viapoint (np.linalg.norm(path[:, None, :] "
                    "- viapoints[None, :, :], axis=-1) has shape (T, N))")
        elif got.shape in ((T,), (T, 1)):
            hint = ("one number per step, but each viapoint needs its own column: is that the distance to the goal "
                    "(d_g) or to a single point? Compare every step with every viapoint")
        elif got.shape == (T, N, 3):
            hint = ("these are the difference vectors; take their length over the last axis "
                    "(np.linalg.norm(..., axis=-1))")
        elif got.shape in ((N,), (1, N)):
            hint = "one row only: the answer needs a row for every step t, not just the minimum at the end"
        else:
            hint = "one row per step of the path, one column per viapoint"
        fail(ex, f"{label}: the answer should have shape (T, N) = ({T}, {N}) for a path of {T} points and {N} "
                 f"viapoints, but it has shape {got.shape}: {hint}")
    if got.dtype.kind != "f":
        fail(ex, f"{label}: the answer should hold floating-point distances in metres, but its dtype is {got.dtype}")
    if not np.all(np.isfinite(got)):
        fail(ex, f"{label}: the answer contains NaN or infinite values")
    if not np.allclose(got, expected, atol=atol, rtol=0):
        for wrong, hint in _slips_of_running_min(path, viapoints, goals):
            if np.allclose(got, wrong, atol=atol, rtol=0) and not np.allclose(wrong, expected, atol=atol, rtol=0):
                fail(ex, f"{label}: {hint}")
        if N > 1 and np.allclose(got, got[:, :1], atol=atol, rtol=0):
            fail(ex, f"{label}: all {N} columns are the same, but each viapoint has a column of its own: compare "
                     "every point of the path with every viapoint (path[:, None, :] - viapoints[None, :, :])")
        if np.any(np.diff(got, axis=0) > atol):
            t, n = np.argwhere(np.diff(got, axis=0) > atol)[0]
            fail(ex, f"{label}: column {n} grows from step {t} to step {t + 1} ({got[t, n]:.6g} -> "
                     f"{got[t + 1, n]:.6g}); a running minimum never goes up: row t + 1 is the smaller of row t and "
                     "the distances at step t + 1")
    expect_array(ex, label, got, expected, atol=atol)


def _replay_observations(n_viapoints, demo: int):
    """Step ``TCPMeatHookEnv`` along expert demonstration ``demo``; returns the path it went (T, 3), the
    viapoints (N, 3), the goal and the running minima the env put into its observations (T, N)."""
    from irl_course.robot.envs import meat_hook as mh

    env = mh.TCPMeatHookEnv(viapoints=n_viapoints)
    n, ws, path = env.n_viapoints, env.task.workspace, mh.expert_paths()[demo]
    obs, _ = env.reset(options={"start": ws.project(path[0])})
    points, seen = [env.tcp.copy()], [obs[3:3 + n]]
    for target in path[1:]:
        obs, _, terminated, truncated, _ = env.step(np.clip(target - env.tcp, -mh.STEP_SIZE, mh.STEP_SIZE))
        points.append(env.tcp.copy()), seen.append(obs[3:3 + n])
        if terminated or truncated:
            break
    env.close()
    return np.array(points), env.task.viapoints.copy(), env.task.goal.copy(), np.array(seen, dtype=float)


def running_min_distances(fn) -> None:
    """Exercise 11.1: ``fn(path, viapoints)`` returns the (T, N) running minimum distances of Table 8.2,
    row t = min over s <= t of ||P_s - v_n||, for a path (T, 3) and viapoints (N, 3)."""
    from irl_course.robot.envs.meat_hook import GOAL

    ex = "Exercise 11.1 (running-minimum viapoint distances)"
    path = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [3.0, 4.0, 0.0], [0.0, 4.0, 0.0]])
    viapoints = np.array([[3.0, 4.0, 0.0], [0.0, 4.0, 3.0]])
    expected = np.array([[5.0, 5.0], [4.0, 5.0], [0.0, np.sqrt(18.0)], [0.0, 3.0]])
    label = "the hand-solved path (0,0,0) (3,0,0) (3,4,0) (0,4,0) with v_1 = (3,4,0), v_2 = (0,4,3)"
    got = call(ex, fn, path.copy(), viapoints.copy())
    _expect_running_min(ex, label, got, path, viapoints, expected, (GOAL, path[-1]), atol=1e-9)
    n_cases = 1

    rng = np.random.default_rng(111)
    walk = np.cumsum(rng.normal(0.0, 0.05, (30, 3)), axis=0)
    points = walk[rng.choice(30, 5, replace=False)] + rng.normal(0.0, 0.02, (5, 3))
    got = call(ex, fn, walk.copy(), points.copy())
    _expect_running_min(ex, "a random 3-D walk of 30 points with 5 viapoints near it", got, walk, points,
                        np.minimum.accumulate(_distances(walk, points), axis=0), (GOAL, walk[-1]), atol=1e-9)
    n_cases += 1

    for n_viapoints, demo in ((4, 0), (100, 3)):
        path, viapoints, goal, seen = _replay_observations(n_viapoints, demo)
        got = call(ex, fn, path.copy(), viapoints.copy())
        label = (f"expert demonstration {demo} replayed through TCPMeatHookEnv(viapoints={n_viapoints}) "
                 f"({len(path)} points): your answer against the env's observations obs[3:3+N]")
        # the env stores float32 observations: agree to float32 precision on distances under 2 m
        _expect_running_min(ex, label, got, path, viapoints, seen, (goal, path[-1]), atol=1e-6)
        n_cases += 1
    passed(ex, n_cases)


# -- exercise 11.2: DTW ---------------------------------------------------------------------------------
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

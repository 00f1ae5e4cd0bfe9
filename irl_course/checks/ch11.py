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
sum of Euclidean distances |a_i - b_j| over a monotone matching with steps (1, 0), (0, 1), (1, 1) that pairs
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

Hand-solved cases for one step of the IRL loop (exercise 11.4; the projection variant of Abbeel and Ng 2004,
section 3.1). mu_bar starts at mu_0 and moves to the point of [mu_bar, mu_i] nearest mu_E, alpha clipped to [0, 1];
then w = (mu_E - mu_bar) / |mu_E - mu_bar|_2:

* mu_E = (2, 2), policies (0, 0), (4, 0), (0, 4): alpha = 1/2, mu_bar = (2, 0); then alpha = 8/20, mu_bar = (1.2, 1.6);
  w = (2, 1)/sqrt 5. Projecting only onto [mu_0, mu_last] gives (0, 2) and w = (1, 0);
* mu_E = (3, 1), policies (0, 0), (1, 0): alpha = 3 is clipped to 1, mu_bar = (1, 0), w = (2, 1)/sqrt 5. Unclipped,
  mu_bar = (3, 0) and w = (0, 1). With mu_E = (0, 2) and policies (1, 1), (2, 1), alpha = -1 is clipped to 0;
* the same mu twice (the solver found nothing new): the segment has length 0, mu_bar stays, nothing is NaN.

The meat-hook cases use mu_E of the 10 demonstrations and scripted paths from their starts; on them alpha is
2.19 and -1.19 (N = 2) and 1.10 (N = 4) at some steps, so the clipping is exercised on the real features too.

Hand-solved cases for the GAIL reward from logits (exercise 11.5): -log(1 - sigmoid(l)) = softplus(l), so logit 0 gives
log 2, log 4 gives log 5 (D = 4/5) and -log 4 gives log 1.25; logit 1000 gives 1000, where the literal formula
gives inf (float64 from about 37, float32 from about 17). log D, log(1 - D), -log D, the logit and D itself are
each named when they come back.

Hand-made paths for the success test (exercise 11.6), offsets from the hook tip G, compared with
``MeatHookTask(goal=G).success_along``: straight down from 6.5 cm, 1 cm a step, succeeds at the steps ending 1.5 cm
and 0.5 cm above and 0.5 cm under G, not at the step that starts under G's height (rule 2); rising from under G to
1 mm above it and stepping down 2.5 mm, and moving level from the side at 3 mm above G and dipping, never succeed
(rule 5, the module docstring's two ways to game a one-step test); armed, out of the cylinder and back in low never
succeeds; creeping down 1 mm a step succeeds only at the final 5.5 mm drop (rule 3); a start inside the cylinder at
3.2 cm arms the test from P_0; a descent from 2.5 cm never arms it.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from irl_course.checks import call, exercise, expect_array, expect_scalar, fail, passed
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
    from irl_course.capstone import demonstrations as expert_data
    from irl_course.robot.envs import meat_hook_env as mhe
    from irl_course.robot.envs import meat_hook_task as mht

    env = mhe.TCPMeatHookEnv(viapoints=n_viapoints)
    n, ws, path = env.n_viapoints, env.task.workspace, expert_data.expert_paths()[demo]
    obs, _ = env.reset(options={"start": ws.project(path[0])})
    points, seen = [env.tcp.copy()], [obs[3:3 + n]]
    for target in path[1:]:
        obs, _, terminated, truncated, _ = env.step(np.clip(target - env.tcp, -mht.STEP_SIZE, mht.STEP_SIZE))
        points.append(env.tcp.copy()), seen.append(obs[3:3 + n])
        if terminated or truncated:
            break
    env.close()
    return np.array(points), env.task.viapoints.copy(), env.task.goal.copy(), np.array(seen, dtype=float)


@exercise("Exercise 11.1 (running-minimum viapoint distances)")
def running_min_distances(fn) -> None:
    """Exercise 11.1: ``fn(path, viapoints)`` returns the (T, N) running minimum distances of Table 8.2,
    row t = min over s <= t of ||P_s - v_n||, for a path (T, 3) and viapoints (N, 3)."""
    from irl_course.robot.envs.meat_hook_task import GOAL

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


@exercise("Exercise 11.2 (DTW distance)")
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
    """The classic slip: evenly spaced sample numbers, not evenly spaced distances."""
    k = np.linspace(0, len(traj) - 1, n_points)
    return np.stack([np.interp(k, np.arange(len(traj)), traj[:, d]) for d in range(traj.shape[1])], axis=1)


@exercise("Exercise 11.3 (resampling by arc length)")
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


# -- exercise 11.4: one step of the IRL loop (apprenticeship learning, projection variant) ------------------
def _fold_projection(mu_E: np.ndarray, mus: np.ndarray, *, clip: bool = True) -> tuple[np.ndarray, list[float]]:
    """mu_bar after projecting mu_E onto the segments [mu_bar, mu_i] for i = 1 .. n in turn (Abbeel and Ng 2004,
    section 3.1), and the alpha of each step (unclipped). ``clip=True`` is the library's ``projection_step``."""
    from irl_course.irl.apprenticeship import projection_step

    mu_bar, alphas = np.array(mus[0], dtype=float), []
    for mu in mus[1:]:
        step = mu - mu_bar
        sq = float(step @ step)
        alphas.append(float(step @ (mu_E - mu_bar)) / sq if sq > 0 else 0.0)
        mu_bar = projection_step(mu_E, mu_bar, mu) if clip else mu_bar + alphas[-1] * step
    return mu_bar, alphas


def _held_path(points, length: int = 76) -> np.ndarray:
    """Straight 0.02 m steps through ``points``, then held at the last one: a policy's path of ``length`` points."""
    out = [np.asarray(points[0], dtype=float)]
    for a, b in zip(points[:-1], points[1:]):
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / 0.0199)))
        out.extend(a + (b - a) * k / n for k in range(1, n + 1))
    out.extend([out[-1]] * max(0, length - len(out)))
    return np.array(out[:length])


@lru_cache(maxsize=4)
def _meat_hook_policies(n_viapoints: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """mu_E of the 10 demonstrations (``irl_loop.expert_feature_expectations``) and the feature expectations of
    scripted policies run from the demonstrations' starts, in the env's convention (Eq. 3.29 with gamma 0.99)."""
    from irl_course.capstone import protocol
    from irl_course.capstone.methods import irl_loop
    from irl_course.robot.envs import meat_hook_env as mhe
    from irl_course.robot.envs import meat_hook_task as mht

    task = mht.MeatHookTask(n_viapoints)
    starts = protocol.training_starts()
    goal, edge, top = task.goal, task.viapoints[0], task.viapoints[1]
    routes = {
        "straight to the hook": lambda s: [s, goal],
        "over the distraction point": lambda s: [s, mht.DISTRACTION, goal],
        "through the table edge and the hook top": lambda s: [s, edge, top, goal],
        "30 cm too high": lambda s: [s, s + [0.0, 0.0, 0.3], goal + [0.0, 0.0, 0.3]],
        "standing still": lambda s: [s, s],
    }
    mus = {}
    for name, route in routes.items():
        trajectories = mhe.demonstrations_to_trajectories([_held_path(route(s)) for s in starts], n_viapoints)
        mus[name] = mht.meat_hook_feature_expectations(trajectories, task.n, protocol.GAMMA)
    return irl_loop.expert_feature_expectations(n_viapoints), mus


def _irl_step_cases() -> list[tuple[str, np.ndarray, np.ndarray]]:
    """(label, mu_E, mus) for exercise 11.4: hand-solved ones first (answers in the notebook), then the
    meat-hook features."""
    cases = [
        ("mu_E = (1, 1), policies (0, 0), (2, 0) [alpha = 1/2: mu_bar = (1, 0), w = (0, 1)]",
         np.array([1.0, 1.0]), np.array([[0.0, 0.0], [2.0, 0.0]])),
        ("mu_E = (3, 1), policies (0, 0), (1, 0) [alpha = 3, clipped to 1: mu_bar = (1, 0), w = (2, 1)/sqrt 5]",
         np.array([3.0, 1.0]), np.array([[0.0, 0.0], [1.0, 0.0]])),
        ("mu_E = (0, 2), policies (1, 1), (2, 1) [alpha = -1, clipped to 0: mu_bar = (1, 1), w = (-1, 1)/sqrt 2]",
         np.array([0.0, 2.0]), np.array([[1.0, 1.0], [2.0, 1.0]])),
        ("mu_E = (2, 2), policies (0, 0), (4, 0), (0, 4) [two steps: mu_bar = (2, 0), then (1.2, 1.6); "
         "w = (2, 1)/sqrt 5]", np.array([2.0, 2.0]), np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 4.0]])),
        ("mu_E = (0, 0, 0), one policy (1, 2, 3) [mu_bar = mu_0, w = -(1, 2, 3)/sqrt 14]",
         np.zeros(3), np.array([[1.0, 2.0, 3.0]])),
        ("mu_E = (0, 1), policies (1, 0), (1, 0) [the solver returned the same mu twice: mu_bar = (1, 0), "
         "w = (-1, 1)/sqrt 2]", np.array([0.0, 1.0]), np.array([[1.0, 0.0], [1.0, 0.0]])),
    ]
    for n_viapoints, sequence in ((2, ("over the distraction point", "30 cm too high")),
                                  (2, ("30 cm too high", "over the distraction point")),
                                  (2, ("straight to the hook", "over the distraction point",
                                       "through the table edge and the hook top", "standing still")),
                                  (4, ("straight to the hook", "30 cm too high", "over the distraction point",
                                       "through the table edge and the hook top"))):
        mu_E, mus = _meat_hook_policies(n_viapoints)
        cases.append((f"the meat-hook features with N = {n_viapoints} (phi = [d_g, d_v]): mu_E of the 10 "
                      f"demonstrations, then the policies {', '.join(repr(s) for s in sequence)}",
                      mu_E.copy(), np.stack([mus[s] for s in sequence])))
    return cases


def _vector(ex: str, label: str, what: str, got, k: int) -> np.ndarray:
    if not isinstance(got, np.ndarray):
        fail(ex, f"{label}: {what} should be a numpy array of shape ({k},), but it is {type(got).__name__}")
    if got.shape != (k,):
        fail(ex, f"{label}: {what} should have shape ({k},), one entry per feature, but it has shape {got.shape}")
    if got.dtype.kind not in "fiu":
        fail(ex, f"{label}: {what} should hold numbers, but its dtype is {got.dtype}")
    return got.astype(float)


@exercise("Exercise 11.4 (one step of the IRL loop)")
def irl_step(fn) -> None:
    """Exercise 11.4: ``fn(mu_E, mus)`` returns ``(mu_bar, w)``: mu_bar after the projection steps of
    apprenticeship learning over the policies' feature expectations ``mus`` (n, k) (mu_bar = mus[0], then
    the nearest point to mu_E on the segment [mu_bar, mus[i]], alpha clipped to [0, 1], for i = 1 .. n-1)
    and the next weights w = (mu_E - mu_bar) / |mu_E - mu_bar|_2 (Abbeel and Ng 2004, thesis Algorithm 5)."""
    ex = "Exercise 11.4 (one step of the IRL loop)"
    cases = _irl_step_cases()
    for label, mu_E, mus in cases:
        k = mu_E.size
        got = _call_quietly(ex, fn, mu_E.copy(), mus.copy())
        if isinstance(got, np.ndarray) and got.shape == (k,):
            fail(ex, f"{label}: you returned one array; return the pair (mu_bar, w), the point found by the "
                     "projection and the weights of the next reward")
        try:
            got_bar, got_w = got
        except (TypeError, ValueError):
            fail(ex, f"{label}: return the pair (mu_bar, w), two arrays of shape ({k},); got {type(got).__name__}")
        got_bar = _vector(ex, label, "mu_bar (the first thing returned)", got_bar, k)
        got_w = _vector(ex, label, "w (the second thing returned)", got_w, k)
        mu_bar, alphas = _fold_projection(mu_E, mus)
        w = (mu_E - mu_bar) / np.linalg.norm(mu_E - mu_bar)
        scale = max(1.0, float(np.abs(mus).max()))
        atol = 1e-9 * scale

        def near(a, b, tol=atol):
            return bool(np.all(np.isfinite(a)) and np.allclose(a, b, atol=tol, rtol=0))

        if near(got_bar, w, 1e-9) and near(got_w, mu_bar) and not near(mu_bar, w, 1e-9):
            fail(ex, f"{label}: the two results are swapped: return (mu_bar, w), the point first")
        if not np.all(np.isfinite(got_bar)):
            hint = ""
            if any(np.allclose(a, b) for a, b in zip(mus[:-1], mus[1:])):
                hint = (": a new policy with the same mu as mu_bar (the solver found nothing new) makes the segment "
                        "of length 0 and alpha = 0/0; then keep mu_bar as it is")
            fail(ex, f"{label}: mu_bar contains NaN or infinite values{hint}")
        if not near(got_bar, mu_bar):
            unclipped, _ = _fold_projection(mu_E, mus, clip=False)
            outside = [(i + 1, a) for i, a in enumerate(alphas) if not 0.0 <= a <= 1.0]
            slips = [
                (unclipped, "alpha is not clipped: at the step to policy {} it is {:.4g}, outside [0, 1]. The "
                            "projection is the nearest point of the *segment* [mu_bar, mu_i], so clip alpha to "
                            "[0, 1] (np.clip); then mu_bar stays a mixture of the policies found, which a "
                            "policy can actually realise".format(*(outside[0] if outside else (0, 0.0)))),
                (mus[-1], "mu_bar is the last policy's mu; it is the point the projection steps reach, starting "
                          "at mu_bar = mus[0] and stepping towards each later policy in turn"),
                (_fold_projection(mu_E, mus[[0, -1]])[0],
                 "you projected onto the segment from mus[0] to the last policy only; mu_bar moves step by step: "
                 "mu_bar = mus[0], then for each later mu_i, mu_bar = nearest point to mu_E on [mu_bar, mu_i]"),
                (mus.mean(axis=0), "mu_bar is the plain mean of the policies' mu; the projection step picks the "
                                   "point of the segment [mu_bar, mu_i] nearest mu_E, with alpha = "
                                   "(mu_i - mu_bar).(mu_E - mu_bar) / |mu_i - mu_bar|^2"),
                (mus[0], "mu_bar is still mus[0]: step towards each later policy, mu_bar = mu_bar + alpha "
                         "(mu_i - mu_bar)"),
            ]
            for wrong, hint in slips:
                if near(got_bar, wrong) and not near(wrong, mu_bar):
                    fail(ex, f"{label}: {hint}")
        expect_array(ex, f"mu_bar for {label}", got_bar, mu_bar, atol=atol)
        if not np.all(np.isfinite(got_w)):
            fail(ex, f"{label}: w contains NaN or infinite values")
        t = float(np.linalg.norm(mu_E - mu_bar))
        if not near(got_w, w, 1e-9):
            before = _fold_projection(mu_E, mus[:-1])[0] if len(mus) > 1 else mus[0]
            slips = [
                (-w, "w has the wrong sign: it points from mu_E to mu_bar. It must point from mu_bar towards mu_E, "
                     "w = (mu_E - mu_bar) / |mu_E - mu_bar|, so that the features the expert keeps smaller than "
                     "the policies so far (on the meat hook: the distances) get negative weights"),
                (w * t, "w is not normalised: divide mu_E - mu_bar by its length |mu_E - mu_bar|_2 "
                        "(Abbeel and Ng keep |w|_2 <= 1; the margin t is that length)"),
                ((mu_E - mu_bar) / np.abs(mu_E - mu_bar).sum(),
                 "w is divided by the sum of absolute values (the L1 norm); use the Euclidean length, "
                 "np.linalg.norm(mu_E - mu_bar)"),
                (-w * t, "w is not normalised and has the wrong sign: w = (mu_E - mu_bar) / |mu_E - mu_bar|_2"),
                ((mu_E - before) / np.linalg.norm(mu_E - before),
                 "w comes from mu_bar before the last projection step; Algorithm 5 takes the next weights from "
                 "the mu_bar you have just computed"),
                ((mu_E - mus[-1]) / np.linalg.norm(mu_E - mus[-1]),
                 "w points from the last policy's mu to mu_E; in the projection variant it points from mu_bar"),
            ]
            for wrong, hint in slips:
                if near(got_w, wrong, 1e-9) and not near(wrong, w, 1e-9):
                    fail(ex, f"{label}: {hint}")
            norm = float(np.linalg.norm(got_w))
            if abs(norm - 1.0) > 1e-6:
                fail(ex, f"{label}: w should have length 1, but |w|_2 = {norm:.6g}")
        expect_array(ex, f"w for {label}", got_w, w, atol=1e-9)
    passed(ex, len(cases))


# -- exercise 11.5: the GAIL reward from the discriminator's logits --------------------------------------
def _softplus(x: np.ndarray) -> np.ndarray:
    return np.logaddexp(0.0, np.asarray(x, dtype=float))


@exercise("Exercise 11.5 (GAIL reward from logits)")
def reward_from_logits(fn) -> None:
    """Exercise 11.5: ``fn(logits)`` = -log(1 - D) with D = sigmoid(logits), elementwise, an array of the
    logits' shape, finite for every finite logit. D is the probability that the pair is the expert's (label 1
    in the discriminator loss, ``irl_course.irl.gail``), so the reward is log(1 + e^logit) = softplus(logit)."""
    ex = "Exercise 11.5 (GAIL reward from logits)"
    logits = np.array([0.0, np.log(4.0), -np.log(4.0), 2.0])
    label = "logits [0, log 4, -log 4, 2] (D = 1/2, 4/5, 1/5, 0.881)"
    got = _call_quietly(ex, fn, logits.copy())
    expected = _softplus(logits)
    if isinstance(got, np.ndarray) and got.shape == logits.shape and got.dtype.kind == "f" \
            and np.all(np.isfinite(got)) and not np.allclose(got, expected, atol=1e-6):
        d = 1.0 / (1.0 + np.exp(-logits))
        slips = [
            (np.log(d), "this is log D, the 'log_d' reward: always negative, so an agent is paid to end episodes "
                        "early. The GAIL reward here is -log(1 - D), always positive"),
            (np.log(1.0 - d), "the sign is flipped: this is log(1 - D), always negative. The reward is -log(1 - D) "
                              "= log(1 + e^logit)"),
            (-np.log(d), "this is -log D: it pays the pairs the discriminator thinks are the *policy's*. D = "
                         "sigmoid(logit) is the probability that the pair is the expert's (the expert's label is 1 "
                         "in discriminator_loss), and the reward is -log(1 - D), which grows with the logit"),
            (logits, "this is the logit itself, log D - log(1 - D) (the 'logit' reward of reward_from_logits); GAIL's is -log(1 - D)"),
            (d, "this is D = sigmoid(logit) itself; the reward is -log(1 - D)"),
        ]
        for wrong, hint in slips:
            if np.allclose(got, wrong, atol=1e-6):
                fail(ex, f"{label}: expected {_brief_list(expected)}, got {_brief_list(got)}: {hint}")
        if np.any(got < 0):
            fail(ex, f"{label}: the reward -log(1 - D) is positive for every logit, got {_brief_list(got)}")
    if isinstance(got, np.ndarray) and got.shape == logits.shape and got.dtype.kind == "f" \
            and np.any(np.isnan(got)):
        fail(ex, f"{label}: the reward contains NaN or infinite values, {_brief_list(got)}: the input is logits "
                 "(any real number), not probabilities: D = 1 / (1 + exp(-logit)) first, or better log(1 + e^logit)")
    _expect_reward(ex, label, got, logits)
    n_cases = 1

    batch = np.array([[-3.0], [0.5], [7.0]])
    got = _call_quietly(ex, fn, batch.copy())
    _expect_reward(ex, "a batch of logits of shape (3, 1), as a discriminator network outputs them", got, batch)
    n_cases += 1

    for big, what in ((np.array([-1000.0, -50.0, 30.0, 40.0, 100.0, 1000.0]), "float64"),
                      (np.array([-100.0, 17.0, 20.0, 50.0, 100.0], dtype=np.float32), "float32, as torch computes")):
        got = _call_quietly(ex, fn, big.copy())
        _expect_reward(ex, f"large logits {big.tolist()} ({what})", got, big)
        n_cases += 1
    passed(ex, n_cases)


def _call_quietly(ex: str, fn, *args):
    """``call`` with numpy's overflow / 0-division warnings off: the check explains what they mean."""
    with np.errstate(over="ignore", divide="ignore", invalid="ignore", under="ignore"):
        return call(ex, fn, *args)


def _expect_reward(ex: str, label: str, got, logits: np.ndarray) -> None:
    """``got`` must be softplus(logits): an array of their shape, finite, to 1e-5 relative."""
    expected = _softplus(logits)
    if not isinstance(got, np.ndarray):
        fail(ex, f"{label}: the reward should be a numpy array of shape {logits.shape}, but it is "
                 f"{type(got).__name__}")
    if got.shape != logits.shape:
        fail(ex, f"{label}: the reward should have the logits' shape {logits.shape}, one reward per pair, but it has "
                 f"shape {got.shape}")
    if got.dtype.kind not in "fiu":
        fail(ex, f"{label}: the reward should hold numbers, but its dtype is {got.dtype}")
    values = got.astype(float).ravel()
    bad = ~np.isfinite(values)
    if np.any(bad):
        i = int(np.argmax(bad))
        fail(ex, f"{label}: the reward for the logit {logits.ravel()[i]:g} is {values[i]}, but it should be "
                 f"{expected.ravel()[i]:.6g}. Not numerically stable: for a large logit D = sigmoid(logit) rounds "
                 "to 1.0 (in float32 from a logit of about 17), so log(1 - D) = log 0, and exp(logit) overflows "
                 "beyond about 709 (float64) or 88 (float32). Compute -log(1 - D) = log(1 + e^logit) without "
                 "forming D: np.logaddexp(0, logit), or max(logit, 0) + log1p(exp(-|logit|))")
    error = np.abs(values - expected.ravel()) - 1e-5 * np.abs(expected.ravel())
    if np.any(error > 1e-6):
        i = int(np.argmax(error))
        close = abs(values[i] - expected.ravel()[i]) <= 1e-2 * max(1.0, abs(expected.ravel()[i]))
        stable = ("Compute log(1 + e^logit) without forming 1 - D: np.logaddexp(0, logit), or max(logit, 0) + "
                  "log1p(exp(-|logit|))")
        if close:
            hint = ("nearly right: is there an epsilon in the formula? An epsilon added inside the log shifts every "
                    f"reward and caps it at -log(epsilon). {stable}")
        elif np.abs(logits).max() > 20:
            hint = ("for large logits 1 - D loses its digits to rounding, and an epsilon added inside the log caps "
                    f"the reward at -log(epsilon). {stable}")
        else:
            hint = "the reward is -log(1 - D) = log(1 + e^logit), with D = sigmoid(logit)"
        fail(ex, f"{label}: the reward for the logit {logits.ravel()[i]:g} is {values[i]:.8g}, but it should be "
                 f"{expected.ravel()[i]:.8g}: {hint}")


def _brief_list(x) -> str:
    return "[" + ", ".join(f"{float(v):.4g}" for v in np.ravel(x)) + "]"


# -- exercise 11.6: the from-above success test ------------------------------------------------------------
def _success_cases(goal: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """Hand-made paths P_0 .. P_T (offsets from the hook tip ``goal``, metres) with what each one tests."""
    def rel(*offsets):
        return goal + np.array(offsets, dtype=float)

    side = [(x, 0.0, 0.003) for x in (-0.1, -0.081, -0.062, -0.043, -0.024, -0.005)]
    return [
        ("straight down onto the tip from 6.5 cm above it, 1 cm a step, and on under it (success at the steps "
         "that end within 2 cm of the tip, not at the step that starts under the tip's height)",
         rel(*[(0.0, 0.0, z) for z in (0.065, 0.055, 0.045, 0.035, 0.025, 0.015, 0.005, -0.005, -0.008)])),
        ("rising from under the tip to 1 mm above it and stepping down 2.5 mm (the first way to game a one-step "
         "test in the meat_hook module docstring: never success)",
         rel(*[(0.0, 0.0, z) for z in (-0.045, -0.035, -0.025, -0.015, -0.005, 0.001, -0.0015)])),
        ("level from the side at 3 mm above the tip's height, dipping 2.5 mm on the last step (the second way to "
         "game it: never success)", rel(*side, (-0.005, 0.0, 0.0005))),
        ("armed 5 cm above the tip, then out of the approach cylinder, down to 4 mm above the tip's height "
         "outside it, back in level and a dip (it left the cylinder: never success)",
         rel((0.0, 0.0, 0.05), (0.025, 0.0, 0.05), (0.045, 0.0, 0.05), (0.045, 0.0, 0.03), (0.045, 0.0, 0.01),
             (0.045, 0.0, 0.004), (0.025, 0.0, 0.004), (0.003, 0.0, 0.004), (0.003, 0.0, 0.0015))),
        ("creeping down 1 mm a step inside the cylinder, then sideways, then a real 5.5 mm drop (only the drop "
         "is success)",
         rel((0.0, 0.0, 0.05), (0.0, 0.0, 0.035), (0.0, 0.0, 0.0215), (0.0, 0.0, 0.0205), (0.0, 0.0, 0.0195),
             (0.0, 0.0, 0.0185), (0.0, 0.0, 0.0175), (0.004, 0.0, 0.0175), (0.004, 0.0, 0.012))),
        ("starting inside the cylinder 3.2 cm above the tip, then down 1 cm a step (P_0 arms the test: success "
         "on the second step)", rel((0.01, 0.0, 0.032), (0.01, 0.0, 0.022), (0.01, 0.0, 0.012))),
        ("down from only 2.5 cm above the tip (never 3 cm above it inside the cylinder: not armed, never "
         "success)", rel((0.0, 0.0, 0.025), (0.0, 0.0, 0.015), (0.0, 0.0, 0.005))),
    ]


def _success_reasons(path: np.ndarray, goal: np.ndarray, k: int) -> tuple[list[str], list[str]]:
    """For step k (P_k -> P_{k+1}): the rules of the success test that hold and those that fail, in words."""
    from irl_course.robot.envs import meat_hook_task as mht

    prev, p = path[k], path[k + 1]
    d = float(np.linalg.norm(p - goal))
    lift_prev, lift = float(prev[2] - goal[2]), float(p[2] - goal[2])
    horizontal = np.hypot(path[:, 0] - goal[0], path[:, 1] - goal[1])
    inside = (horizontal <= mht.APPROACH_RADIUS) & (path[:, 2] >= goal[2] - mht.BELOW_TOLERANCE)
    high = inside & (path[:, 2] >= goal[2] + mht.APPROACH_ARM_HEIGHT)
    rules = [
        (d <= mht.SUCCESS_RADIUS, f"rule 1: P_{k + 1} is {100 * d:.2f} cm from the tip (at most 2 cm)"),
        (lift_prev > 0, f"rule 2: the step starts {1000 * lift_prev:+.1f} mm from the tip's height (it must start "
                        "above it)"),
        (lift_prev - lift >= mht.DESCENT_MIN, f"rule 3: the step goes down by {1000 * (lift_prev - lift):.1f} mm "
                                             "(at least 2 mm)"),
        (lift >= -mht.BELOW_TOLERANCE, f"rule 4: it ends {1000 * lift:+.1f} mm from the tip's height (no lower "
                                      "than -10 mm)"),
    ]
    held, failed = [text for ok, text in rules if ok], [text for ok, text in rules if not ok]
    starts = [s for s in range(k + 2) if high[s]]
    armed_at = next((s for s in starts if np.all(inside[s:k + 2])), None)      # the earliest that still counts
    if armed_at is not None:
        held.append(f"rule 5: armed, P_{armed_at} was inside the approach cylinder at least 3 cm above the tip "
                    f"and the path has not left the cylinder since (P_0 counts)")
    elif starts:
        s = starts[-1]
        out = s + int(np.argmin(inside[s:k + 2]))
        failed.append(f"rule 5: P_{s} armed the test (inside the cylinder, 3 cm above the tip), but P_{out} is "
                      "outside the cylinder (more than 2 cm from the tip's vertical axis, or more than 1 cm under "
                      "the tip), which disarms it until the path is 3 cm above the tip inside the cylinder again")
    else:
        failed.append(f"rule 5: not armed, no point P_0 .. P_{k + 1} is inside the approach cylinder (within 2 cm "
                      "of the tip's vertical axis) at least 3 cm above the tip: the path never came from above")
    return held, failed


@exercise("Exercise 11.6 (the from-above success test)")
def success_along(fn) -> None:
    """Exercise 11.6: ``fn(path, goal)`` returns the from-above success test (module docstring of
    ``irl_course.robot.envs.meat_hook_task``) at every step of a path P_0 .. P_T (T + 1, 3) to the hook tip
    ``goal`` (3,): a boolean array (T,) whose entry k is the test for the step P_k -> P_{k+1}, as
    ``MeatHookTask(goal=goal).success_along(path)`` gives it."""
    from irl_course.capstone import demonstrations as expert_data
    from irl_course.robot.envs import meat_hook_task as mht

    ex = "Exercise 11.6 (the from-above success test)"
    other = mht.GOAL + np.array([0.12, -0.1, 0.05])
    cases = [(label, path, mht.GOAL, "the hook tip GOAL") for label, path in _success_cases(mht.GOAL)]
    cases += [(label, path, other, f"another hook tip, {np.round(other, 4).tolist()}")
              for label, path in _success_cases(other)[:3]]
    cases += [(f"expert demonstration {i} ({len(expert_data.expert_paths()[i])} points)", np.array(expert_data.expert_paths()[i]),
               mht.GOAL, "the hook tip GOAL") for i in (0, 3, 9)]
    for label, path, goal, where in cases:
        expected = mht.MeatHookTask(goal=goal).success_along(path)
        T = len(path) - 1
        got = call(ex, fn, path.copy(), goal.copy())
        label = f"{label}, to {where}"
        if not isinstance(got, np.ndarray):
            fail(ex, f"{label}: the answer should be a numpy array of shape (T,) = ({T},), but it is "
                     f"{type(got).__name__}")
        if got.shape != (T,):
            hint = (": one flag per *step*, and a path of T + 1 points makes T steps (entry k is the step P_k -> "
                    "P_{k+1})" if got.shape == (T + 1,) else "")
            fail(ex, f"{label}: the answer should have shape ({T},) for a path of {T + 1} points, but it has shape "
                     f"{got.shape}{hint}")
        if got.dtype != bool:
            fail(ex, f"{label}: the answer should hold True / False (dtype bool), but its dtype is {got.dtype}; "
                     "combine the rules with & on boolean arrays")
        wrong = np.flatnonzero(got != expected)
        if wrong.size:
            k = int(wrong[0])
            held, failed = _success_reasons(path, goal, k)
            if got[k]:
                fail(ex, f"{label}: your test says success at step {k} (P_{k} -> P_{k + 1}), but it is not: "
                         f"{'; '.join(failed)}. (It does satisfy {'; '.join(held) or 'none of the rules'}.)")
            fail(ex, f"{label}: your test says no success at step {k} (P_{k} -> P_{k + 1}), but all five rules "
                     f"hold there: {'; '.join(held)}")
    passed(ex, len(cases))

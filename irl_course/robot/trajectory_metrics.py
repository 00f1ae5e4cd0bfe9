"""Distances between trajectories, simple path statistics, and averaging demonstrations with time alignment.

The thesis judged its learned meat-hook trajectories by eye against the expert's (thesis §8.2, Fig. 8.10-8.15).
This module gives the numbers instead:

* how far a trajectory is from the nearest expert demonstration, by dynamic time warping
  (:func:`dtw_distance`) or the discrete Fréchet distance (:func:`discrete_frechet`), via :func:`nearest_demo`;
* the same distances between the demonstrations themselves (:func:`human_spread`): a learned trajectory
  that is as close to the nearest demonstration as two demonstrations are to each other is as good as
  the data can tell;
* :func:`final_distance` (to the hook), :func:`path_length` and :func:`mean_squared_jerk` (smoothness).

And it fixes the "expected trajectory" problem of thesis §8.2, Fig. 8.14: the demonstrations start at
different places and move at different speeds, so at time step t one is already at viapoint v2 while
another is half-way there, and their average over time steps passes below v2 although every single
demonstration goes through it. :func:`average_trajectory` averages by time index (as the thesis did), by
progress along the path (arc length) or after DTW alignment; :func:`min_distance_to_point` measures how
close the average comes to a viapoint (:func:`distances_to_path` for many points at once).

Every trajectory is a point sequence of shape (T, D): T samples of a D-dimensional position (D = 3 for
the TCP, metres). All distances between points are Euclidean. Inputs are checked: a wrong shape, a NaN,
too few points or mismatched D raise ``ValueError`` with the argument's name.

Shapes used below:

=================  ============  ===================================================
name               shape         meaning
=================  ============  ===================================================
``a``, ``traj``    (T, D)        one trajectory, T points in D dimensions
``b``              (U, D)        another one; U may differ from T, D may not
``demos``          n x (T_k, D)  n demonstrations, each of its own length T_k
``path``           (L, 2)        DTW warping path: index pairs (i into a, j into b)
``goal``, ``p``    (D,)          one point
``points``         (n, D)        several points, one a row
=================  ============  ===================================================
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, NamedTuple, Sequence

import numpy as np

THESIS_HORIZON = 75   # time steps the thesis clipped expert and learned trajectories to (§8.2)

Metric = Callable[[np.ndarray, np.ndarray], float]


# -- validation ---------------------------------------------------------------------------------------
def as_trajectory(x, name: str = "trajectory", *, min_points: int = 1) -> np.ndarray:
    """``x`` as a float array of shape (T, D) with finite values and T >= ``min_points``, or ValueError."""
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be an array of numbers of shape (T, D): {exc}") from None
    if arr.ndim != 2:
        hint = " (a single series of T numbers is x[:, None])" if arr.ndim == 1 else ""
        raise ValueError(f"{name} must have shape (T, D), got shape {arr.shape}{hint}")
    if arr.shape[1] == 0:
        raise ValueError(f"{name} has D = 0 coordinates per point, shape {arr.shape}")
    if arr.shape[0] < min_points:
        raise ValueError(f"{name} needs at least {min_points} point(s), got {arr.shape[0]}")
    if not np.all(np.isfinite(arr)):
        bad = int(np.argmax(~np.all(np.isfinite(arr), axis=1)))
        raise ValueError(f"{name} contains NaN or infinite values (first at point {bad}: {arr[bad]})")
    return arr


def _as_point(p, name: str, dim: int) -> np.ndarray:
    arr = np.asarray(p, dtype=float)
    if arr.shape != (dim,):
        raise ValueError(f"{name} must have shape ({dim},) to match the trajectory, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite values: {arr}")
    return arr


def _same_dim(a: np.ndarray, b: np.ndarray, names: str = "a and b") -> None:
    if a.shape[1] != b.shape[1]:
        raise ValueError(f"{names} must have the same number of coordinates D, got {a.shape[1]} and {b.shape[1]}")


def _as_demos(demos, *, min_count: int = 1, min_points: int = 1) -> list[np.ndarray]:
    if isinstance(demos, np.ndarray) and demos.ndim == 2:
        raise ValueError("demos must be a sequence of (T, D) trajectories; got one (T, D) array "
                         "(wrap a single demonstration in a list)")
    demos = [as_trajectory(d, f"demos[{k}]", min_points=min_points) for k, d in enumerate(demos)]
    if len(demos) < min_count:
        raise ValueError(f"need at least {min_count} demonstration(s), got {len(demos)}")
    for k, d in enumerate(demos[1:], start=1):
        _same_dim(demos[0], d, f"demos[0] and demos[{k}]")
    return demos


# -- DTW and Fréchet ----------------------------------------------------------------------------------
def pairwise_distances(a, b) -> np.ndarray:
    """Euclidean distance between every point of ``a`` (T, D) and every point of ``b`` (U, D): shape (T, U)."""
    a, b = as_trajectory(a, "a"), as_trajectory(b, "b")
    _same_dim(a, b)
    return np.linalg.norm(a[:, None, :] - b[None, :, :], axis=-1)


def _coupling_table(cost: np.ndarray, combine: Callable) -> np.ndarray:
    """The dynamic programme shared by DTW and Fréchet: the table R, shape (T + 1, U + 1), for ``cost`` (T, U).

    R[i, j] = combine(cost[i-1, j-1], min(R[i-1, j], R[i, j-1], R[i-1, j-1])), with R[0, 0] = 0 and inf on
    the rest of row 0 and column 0; the three predecessors are the steps "advance in a", "advance in b"
    and "advance in both". DTW combines with + (the cost of the whole path), Fréchet with max (its worst
    pair); R[T, U] is the answer.

    The cells of one anti-diagonal i + j = k depend only on the two anti-diagonals before it, so each one is
    filled in a single vectorised step. To make those steps plain slices, the table is kept skewed:
    S[k, i] = R[i, k - i], one row of S per anti-diagonal. Then R[i-1, j] = S[k-1, i-1],
    R[i, j-1] = S[k-1, i] and R[i-1, j-1] = S[k-2, i-1], and cost's anti-diagonal is a diagonal of cost
    flipped left to right.
    """
    n, m = cost.shape
    flipped = cost[:, ::-1]
    S = np.full((n + m + 1, n + 1), np.inf)
    S[0, 0] = 0.0
    for k in range(2, n + m + 1):
        lo, hi = max(1, k - m), min(n, k - 1)            # the rows i of R that diagonal k crosses
        up, left, diag = S[k - 1, lo - 1:hi], S[k - 1, lo:hi + 1], S[k - 2, lo - 1:hi]
        S[k, lo:hi + 1] = combine(flipped.diagonal(m + 1 - k), np.minimum(np.minimum(up, left), diag))
    i, j = np.ogrid[:n + 1, :m + 1]
    return S[i + j, i]                                   # back to R[i, j]


def _backtrack(R: np.ndarray) -> np.ndarray:
    """The warping path through a filled table, from (0, 0) to (n-1, m-1), as (L, 2) indices into a and b."""
    i, j = R.shape[0] - 1, R.shape[1] - 1
    path = [(i - 1, j - 1)]
    while (i, j) != (1, 1):
        # diagonal first, so ties give the shortest path
        i, j = min(((i - 1, j - 1), (i - 1, j), (i, j - 1)), key=lambda ij: R[ij])
        path.append((i - 1, j - 1))
    return np.array(path[::-1], dtype=np.intp)


def dtw_path(a, b) -> tuple[float, np.ndarray]:
    """DTW distance of ``a`` (T, D) and ``b`` (U, D) and its warping path, shape (L, 2), max(T, U) <= L <= T + U - 1.

    The path pairs a[path[k, 0]] with b[path[k, 1]]; it starts at (0, 0), ends at (T-1, U-1), and each
    step advances one index or both. Every point of either sequence is matched at least once.
    """
    a, b = as_trajectory(a, "a"), as_trajectory(b, "b")
    _same_dim(a, b)
    R = _coupling_table(pairwise_distances(a, b), np.add)
    return float(R[-1, -1]), _backtrack(R)


def dtw_distance(a, b, *, per_step: bool = False) -> float:
    """Dynamic time warping distance between ``a`` (T, D) and ``b`` (U, D), in the points' unit (metres).

    The cheapest monotone matching of the two point sequences: the sum of the Euclidean distances
    |a_i - b_j| over the pairs (i, j) of the optimal warping path (steps (1, 0), (0, 1), (1, 1), ends
    matched to ends). Unnormalised by default, the same value as ``similaritymeasures.dtw`` and
    dtw-python's ``symmetric1`` step pattern; it grows with the number of points, so compare
    trajectories sampled alike (e.g. by :func:`resample_by_arclength`) or pass ``per_step=True``:
    the sum divided by the path's number of pairs L, i.e. the mean distance of a matched pair.

    Symmetric, 0 for identical sequences, and also 0 when one sequence only repeats points of the other
    (a pause). Not a metric: the triangle inequality can fail.
    """
    if not per_step:
        a, b = as_trajectory(a, "a"), as_trajectory(b, "b")
        _same_dim(a, b)
        return float(_coupling_table(pairwise_distances(a, b), np.add)[-1, -1])
    total, path = dtw_path(a, b)
    return total / len(path)


def discrete_frechet(a, b) -> float:
    """Discrete Fréchet distance between ``a`` (T, D) and ``b`` (U, D), in the points' unit (metres).

    Over all monotone matchings (the warping paths of DTW), the smallest possible largest distance of a
    matched pair (Eiter & Mannila 1994): the shortest leash that lets a walker on ``a`` and one on ``b``
    go from start to end, each forward only. A true metric on point sequences up to repeated points; it is
    set by the worst moment, where DTW adds up all of them.
    """
    a, b = as_trajectory(a, "a"), as_trajectory(b, "b")
    _same_dim(a, b)
    return float(_coupling_table(pairwise_distances(a, b), np.maximum)[-1, -1])


METRICS: dict[str, Metric] = {"dtw": dtw_distance, "frechet": discrete_frechet}


def _metric(metric: str | Metric) -> Metric:
    if callable(metric):
        return metric
    if metric not in METRICS:
        raise ValueError(f"unknown metric {metric!r}: use one of {sorted(METRICS)} or a function f(a, b) -> float")
    return METRICS[metric]


class Nearest(NamedTuple):
    """The result of :func:`nearest_demo`: ``distance, index = nearest_demo(...)``."""
    distance: float
    index: int


def nearest_demo(traj, demos: Sequence, metric: str | Metric = "dtw") -> Nearest:
    """Distance from ``traj`` (T, D) to the nearest of ``demos`` (n x (T_k, D)) and that demonstration's index.

    ``metric`` is "dtw" (:func:`dtw_distance`), "frechet" (:func:`discrete_frechet`) or any f(a, b) -> float.
    On ties the lowest index wins.
    """
    traj = as_trajectory(traj, "traj")
    demos = _as_demos(demos)
    _same_dim(traj, demos[0], "traj and demos")
    f = _metric(metric)
    d = np.array([f(traj, demo) for demo in demos], dtype=float)
    k = int(np.argmin(d))
    return Nearest(float(d[k]), k)


@dataclass(frozen=True)
class Spread:
    """How far the demonstrations are from each other under one metric (:func:`human_spread`).

    ``matrix`` (n, n) holds the metric between demonstrations i and j (0 on the diagonal);
    ``mean``, ``min``, ``max`` summarise its n (n - 1) / 2 distinct pairs; ``nearest`` (n,) is each
    demonstration's distance to its nearest other demonstration, the figure to hold
    :func:`nearest_demo` of a learned trajectory against.
    """
    metric: str
    matrix: np.ndarray
    mean: float
    min: float
    max: float
    nearest: np.ndarray

    def as_dict(self) -> dict:
        return {"metric": self.metric, "mean": self.mean, "min": self.min, "max": self.max,
                "nearest": self.nearest.tolist(), "matrix": self.matrix.tolist()}


def human_spread(demos: Sequence, metric: str | Metric = "dtw") -> Spread:
    """``metric`` between every pair of ``demos`` (n >= 2 trajectories (T_k, D)), with a summary.

    The metric is evaluated once per pair i < j and mirrored, so it should be symmetric (DTW and
    Fréchet are).
    """
    demos = _as_demos(demos, min_count=2)
    f = _metric(metric)
    n = len(demos)
    matrix = np.zeros((n, n))
    iu, ju = np.triu_indices(n, k=1)
    for i, j in zip(iu, ju):
        matrix[i, j] = matrix[j, i] = f(demos[i], demos[j])
    pairs = matrix[iu, ju]
    others = matrix + np.diag(np.full(n, np.inf))
    name = metric if isinstance(metric, str) else getattr(metric, "__name__", "custom")
    return Spread(name, matrix, float(pairs.mean()), float(pairs.min()), float(pairs.max()), others.min(axis=1))


# -- single-trajectory statistics ---------------------------------------------------------------------
def final_distance(traj, goal) -> float:
    """Euclidean distance from the last point of ``traj`` (T, D) to ``goal`` (D,), e.g. the hook tip, metres."""
    traj = as_trajectory(traj, "traj")
    return float(np.linalg.norm(traj[-1] - _as_point(goal, "goal", traj.shape[1])))


def path_length(traj) -> float:
    """Length of the polyline through the points of ``traj`` (T, D): the sum of |p_{t+1} - p_t|, metres."""
    traj = as_trajectory(traj, "traj")
    return float(np.linalg.norm(np.diff(traj, axis=0), axis=1).sum())


def mean_squared_jerk(traj, dt: float) -> float:
    """Mean of |jerk|^2 over ``traj`` (T, D) sampled every ``dt`` seconds, T >= 4; in m^2/s^6 for metres.

    The jerk (third derivative of position) by the third forward difference,
    j_t = (p_{t+3} - 3 p_{t+2} + 3 p_{t+1} - p_t) / dt^3, for t = 0 .. T-4; the result is the mean of the
    squared norms |j_t|^2. Smooth human reaching minimises the integrated squared jerk (Flash & Hogan
    1985), so lower is smoother. The value scales as dt^-6: compare trajectories sampled at one rate
    (for env rollouts, dt is the control period).
    """
    traj = as_trajectory(traj, "traj", min_points=4)
    dt = float(dt)
    if not np.isfinite(dt) or dt <= 0:
        raise ValueError(f"dt must be a positive number of seconds, got {dt}")
    jerk = np.diff(traj, n=3, axis=0) / dt**3
    return float(np.mean(np.sum(jerk**2, axis=1)))


def min_distance_to_point(traj, p, *, between_points: bool = True) -> float:
    """How close ``traj`` (T, D) comes to the point ``p`` (D,), metres.

    With ``between_points=True`` (default) the distance to the polyline: the nearest point of any segment
    [p_t, p_{t+1}], so a coarse path that passes through ``p`` between two samples gets 0. With
    ``between_points=False`` only the samples count, min_t |p_t - p| — the running-minimum viapoint
    feature d_v of thesis Table 8.2 at the end of an episode. :func:`distances_to_path` does the same for
    many points at once.
    """
    traj = as_trajectory(traj, "traj")
    p = _as_point(p, "p", traj.shape[1])
    return float(distances_to_path(traj, p[None], between_points=between_points)[0])


def distances_to_path(traj, points, *, between_points: bool = True) -> np.ndarray:
    """How close ``traj`` (T, D) comes to each of ``points`` (n, D): shape (n,), metres.

    Entry k is :func:`min_distance_to_point` of ``points[k]``: with ``between_points=True`` (default) the
    distance to the nearest point of any segment [p_t, p_{t+1}] of the polyline, with ``False`` to the
    nearest sample. Used to measure how far a recorded path strays from a true one (point-to-path, so a
    point shifted along the path costs nothing). Memory grows as n x T x D.
    """
    traj = as_trajectory(traj, "traj")
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != traj.shape[1]:
        raise ValueError(f"points must have shape (n, {traj.shape[1]}) to match the trajectory, got shape {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise ValueError("points contain NaN or infinite values")
    if not between_points or len(traj) == 1:
        return np.linalg.norm(pts[:, None, :] - traj[None], axis=2).min(axis=1, initial=np.inf)
    start, seg = traj[:-1], np.diff(traj, axis=0)                     # (S, D), S = T - 1 segments
    seg_sq = np.sum(seg**2, axis=1)
    rel = pts[:, None, :] - start[None]                                # (n, S, D)
    # where along each segment the foot of the perpendicular from each point falls, clipped to the
    # segment; a zero-length segment (a pause) is its start point
    u = np.divide(np.einsum("nsd,sd->ns", rel, seg), seg_sq, out=np.zeros(rel.shape[:2]), where=seg_sq > 0)
    closest = start[None] + np.clip(u, 0.0, 1.0)[..., None] * seg[None]
    return np.linalg.norm(closest - pts[:, None, :], axis=2).min(axis=1, initial=np.inf)


# -- resampling and averaging -------------------------------------------------------------------------
def _arclength(traj: np.ndarray) -> np.ndarray:
    """Distance travelled along the polyline up to each point, shape (T,), starting at 0."""
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(traj, axis=0), axis=1))])


def _at_arclength(traj: np.ndarray, s_traj: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Points of the polyline at distances ``s`` (K,) along it, by linear interpolation: shape (K, D).

    Pauses (repeated points) are zero-length segments; np.interp handles their repeated s values because
    the repeated points are equal.
    """
    return np.stack([np.interp(s, s_traj, traj[:, d]) for d in range(traj.shape[1])], axis=1)


def resample_by_arclength(traj, step: float) -> np.ndarray:
    """``traj`` (T, D) resampled to equal steps of at most ``step`` along its path: shape (K + 1, D).

    K = ceil(length / step), the fewest steps that fit the bound, and the points sit at arc length
    k length / K, k = 0 .. K, along the polyline: the first and last points of ``traj`` are kept and every
    step is the same, length / K <= ``step`` (equal to it when ``step`` divides the length, a little
    shorter otherwise: 0.1001 m in steps of 0.02 m gives 6 steps of 0.01668 m). No step is longer than
    ``step`` (up to floating-point rounding) and none is a near-zero leftover. The straight-line distance
    between consecutive points is at most the step along the path (equal where the path is straight), so
    the differences fit an action bound of ``step`` per axis — 0.02 m for the meat-hook env (thesis
    Table 8.2). Timing is lost: pauses vanish and a fast and a slow pass along the same path give the
    same points. A path of length 0 gives its single point, shape (1, D).
    """
    traj = as_trajectory(traj, "traj")
    step = float(step)
    if not np.isfinite(step) or step <= 0:
        raise ValueError(f"step must be a positive distance, got {step}")
    s_traj = _arclength(traj)
    total = s_traj[-1]
    if total == 0:
        return traj[:1].copy()
    n_steps = max(1, int(np.ceil(total / step)))
    if n_steps > 1 and total / (n_steps - 1) <= step:   # total / step rounded up past a whole number
        n_steps -= 1
    return _at_arclength(traj, s_traj, np.linspace(0.0, total, n_steps + 1))


def resample_by_progress(traj, n_points: int) -> np.ndarray:
    """``traj`` (T, D) resampled to ``n_points`` points evenly spaced along its path: shape (n_points, D).

    Point k sits at the fraction k / (n_points - 1) of the path length: the first and last points are
    kept, the rest follow distance travelled, not time. Two demonstrations of one path at different
    speeds give the same points. A path of length 0 gives n_points copies of its point.
    """
    traj = as_trajectory(traj, "traj")
    n_points = _count(n_points, "n_points", 2)
    s_traj = _arclength(traj)
    return _at_arclength(traj, s_traj, np.linspace(0.0, s_traj[-1], n_points))


def _count(n, name: str, least: int) -> int:
    if isinstance(n, (bool, np.bool_)) or not isinstance(n, (int, np.integer)) or n < least:
        raise ValueError(f"{name} must be an integer >= {least}, got {n!r}")
    return int(n)


def clip_or_pad(traj, n_points: int) -> np.ndarray:
    """The first ``n_points`` samples of ``traj`` (T, D), its last point repeated if T is shorter: (n_points, D).

    The thesis clipped expert and learned trajectories to 75 time steps (§8.2). What it did with shorter
    ones is not stated; holding the last point is what a demonstration that has arrived does (it stays at
    the hook), and what a finished episode's state would be.
    """
    traj = as_trajectory(traj, "traj")
    n_points = _count(n_points, "n_points", 1)
    if len(traj) >= n_points:
        return traj[:n_points].copy()
    return np.concatenate([traj, np.repeat(traj[-1:], n_points - len(traj), axis=0)])


def dtw_medoid(demos: Sequence) -> int:
    """Index of the demonstration with the smallest summed DTW distance (per step) to all the others."""
    demos = _as_demos(demos)
    if len(demos) == 1:
        return 0
    spread = human_spread(demos, lambda a, b: dtw_distance(a, b, per_step=True))
    return int(np.argmin(spread.matrix.sum(axis=1)))


def average_trajectory(demos: Sequence, align: str | None = None, n_points: int = THESIS_HORIZON, *,
                       iterations: int = 1) -> np.ndarray:
    """The mean of ``demos`` (n x (T_k, D)) as one trajectory of shape (n_points, D).

    ``align`` picks which points are averaged together:

    * ``None`` — by time index, as the thesis computed its expected trajectory (§8.2): each demonstration
      clipped to its first ``n_points`` samples, or padded by holding its last point (:func:`clip_or_pad`),
      then the mean over demonstrations at each time step. Demonstrations that start elsewhere or move at
      another speed are at different places at one time step, so the mean cuts corners (Fig. 8.14).
    * ``"arclength"`` — by progress: each demonstration resampled to ``n_points`` points evenly spaced
      along its own path (:func:`resample_by_progress`), then the mean at each progress fraction. Speed
      and pauses drop out; differences in where a path starts remain (they are real).
    * ``"dtw"`` — by DTW to a reference, DBA-style (Petitjean, Ketterlin & Gançarski 2011, "A global
      averaging method for dynamic time warping"): the reference starts as the DTW medoid
      (:func:`dtw_medoid`) resampled to ``n_points`` by progress; each demonstration is warped onto it
      (:func:`dtw_path`), and each reference point becomes the mean of all demonstration points matched
      to it. ``iterations`` repeats that update (1 = one pass from the medoid).
    """
    demos = _as_demos(demos)
    n_points = _count(n_points, "n_points", 2)
    if align is None:
        return np.mean([clip_or_pad(d, n_points) for d in demos], axis=0)
    if align == "arclength":
        return np.mean([resample_by_progress(d, n_points) for d in demos], axis=0)
    if align == "dtw":
        iterations = _count(iterations, "iterations", 1)
        reference = resample_by_progress(demos[dtw_medoid(demos)], n_points)
        for _ in range(iterations):
            total = np.zeros_like(reference)
            count = np.zeros(n_points)
            for demo in demos:
                _, path = dtw_path(reference, demo)
                np.add.at(total, path[:, 0], demo[path[:, 1]])
                np.add.at(count, path[:, 0], 1.0)
            reference = total / count[:, None]       # every reference index is on every path: count >= n
        return reference
    raise ValueError(f"align must be None, 'arclength' or 'dtw', got {align!r}")

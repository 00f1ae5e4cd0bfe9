"""Timings and convergence facts of the chapter 06 linear-IRL methods (JSON lines).

* LP IRL on Ng and Russell's 5x5 windy gridworld (target: under 1 s per solve);
* apprenticeship learning, projection and max-margin, on a 32x32 windy gridworld with 64 macro-cell
  features (4x4 cells each), gamma = 0.99, exact feature expectations: seconds per iteration (target
  well under 5 s) and |mu_E - mu_bar|_2 after 30 iterations, for five random sparse true rewards, then one line
  counting how many of the five meet the target 0.005 by each measure (projection point, QP mixture of the
  projection's policies, max-margin point);
* MaxEnt IRL on an 8x8 two-peak gridworld from the exact expert visitation.

    python -m benchmarks irl
"""

from __future__ import annotations

import time

import numpy as np

from benchmarks._common import emit, time_per_call
from irl_course.irl.apprenticeship import apprenticeship
from irl_course.irl.features import exact_feature_expectations
from irl_course.irl.gridworlds import macro_cell_features, windy_gridworld
from irl_course.irl.lp_irl import lp_irl_finite, value_iteration_solver
from irl_course.irl.maxent import expected_visitation, maxent_irl, soft_value_iteration
from irl_course.tabular import value_iteration


def main() -> None:
    reward = np.zeros(25)
    reward[4] = 1.0
    mdp = windy_gridworld(5, 5, wind=0.3, gamma=0.9, reward=reward)
    _, pi = value_iteration(mdp)
    for lam in (0.0, 1.05):
        s = time_per_call(lambda: lp_irl_finite(mdp, pi, l1_penalty=lam), min_time=0.3, repeats=3)
        emit({"benchmark": "irl", "case": "lp_irl_finite 5x5 windy", "l1_penalty": lam,
              "seconds_per_solve": round(s, 4)})

    gamma = 0.99
    grid = windy_gridworld(32, 32, wind=0.3, gamma=gamma, sparse=True)
    Phi = macro_cell_features(32, 32, 4) * (1 - gamma)
    solver = value_iteration_solver(grid, Phi, tol=1e-6)
    evaluate = lambda p: exact_feature_expectations(grid, p, Phi)  # noqa: E731
    met = {"projection point": 0, "QP mixture of the projection policies": 0, "max-margin point": 0}
    for seed in range(5):
        rng = np.random.default_rng(seed)
        w_true = np.where(rng.random(64) < 0.1, rng.random(64), 0.0)
        mu_E = evaluate(solver(w_true))
        for method in ("projection", "max_margin"):
            start = time.perf_counter()
            res = apprenticeship(None, None, mu_E, solver=solver, evaluate=evaluate, method=method, iterations=30,
                                 epsilon=1e-6, seed=seed, progress=False)
            elapsed = time.perf_counter() - start
            t = res.history["t"]
            emit({"benchmark": "irl", "case": "apprenticeship 32x32 macro-cells", "method": method, "seed": seed,
                  "iterations": int(t.size), "seconds_per_iteration": round(elapsed / t.size, 3),
                  "distance_after": round(float(res.history["distance"][-1]), 5),
                  "mixture_distance": round(float(np.linalg.norm(mu_E - res.mu_mixture)), 5),
                  "margin_never_increases": bool(np.all(np.diff(t) <= 1e-9))})
            if method == "projection":
                met["projection point"] += int(res.history["distance"][-1] <= 0.005)
                met["QP mixture of the projection policies"] += int(np.linalg.norm(mu_E - res.mu_mixture) <= 0.005)
            else:
                met["max-margin point"] += int(res.history["distance"][-1] <= 0.005)
    emit({"benchmark": "irl", "case": "apprenticeship 32x32 macro-cells, target |mu_E - mu_bar| <= 0.005 in 30 iterations",
          "rewards_meeting_target_of_5": met})

    n, T = 8, 20
    r, c = np.divmod(np.arange(n * n), n)
    true = np.exp(-((r - 1) ** 2 + (c - 6) ** 2) / 4) + 0.7 * np.exp(-((r - 6) ** 2 + (c - 2) ** 2) / 4)
    mdp = windy_gridworld(n, n, wind=0.1, gamma=1.0, reward=true)
    policy, _ = soft_value_iteration(mdp, true, T)
    D_E = expected_visitation(mdp, policy, mdp.initial)
    start = time.perf_counter()
    res = maxent_irl(mdp, np.eye(n * n), D_E, horizon=T)
    emit({"benchmark": "irl", "case": "maxent 8x8 two peaks, exact visitation",
          "seconds": round(time.perf_counter() - start, 3),
          "max_visitation_error": float(np.abs(res.visitation - D_E).max()),
          "pearson": round(float(np.corrcoef(res.reward, true)[0, 1]), 4)})


if __name__ == "__main__":
    main()

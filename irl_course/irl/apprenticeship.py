"""Apprenticeship learning via IRL (Abbeel and Ng 2004; thesis section 3.4.2, Eq. 3.29-3.30, Algorithm 5).

The reward is R(s) = w . phi(s), so the value of any policy is V^pi = w . mu^pi: a policy that matches
the expert's feature expectations mu_E matches the expert's value for every w with |w|_2 <= 1 up to
|mu_E - mu^pi|_2. The algorithm builds policies pi_0, pi_1, ... until some mixture of them is that close:

* ``method="max_margin"`` (Eq. 3.30): w_i, t_i = argmax_{|w|_2 <= 1} min_{j < i} w . (mu_E - mu_j). By
  convex duality t_i is the distance from mu_E to the convex hull of mu_0 .. mu_{i-1}, and w_i points
  from the nearest hull point to mu_E. We solve it in that dual form: the simplex-constrained least
  squares min_{lambda in simplex} |mu_E - sum_j lambda_j mu_j|^2, by scipy.optimize.nnls (no SOCP solver), then
  w_i = (mu_E - mu_bar) / t_i. The same QP gives the final mixture weights.
* ``method="projection"``: no QP in the loop. Keep a point mu_bar in the hull and, after each new
  mu_i, move it to the point of the segment [mu_bar, mu_i] nearest mu_E (Abbeel and Ng section 3.1;
  clipped to the segment, which keeps mu_bar in the hull even with an inexact solver). w_i = mu_E - mu_bar,
  t_i = |w_i|_2, which therefore never increases.

Each iteration (Algorithm 5, lines 4-8): w from the step above, pi_i = solver(w), mu_i = evaluate(pi_i).
It stops when t_i <= epsilon. The answer is not one policy but a mixture: play pi_j with probability
lambda_j (from the QP) and its feature expectations are sum_j lambda_j mu_j, within t of mu_E.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.optimize import nnls

from irl_course.irl.demonstrations import Trajectories
from irl_course.irl.features import feature_expectations
from irl_course.irl.lp_irl import sampling_evaluator
from irl_course.utils.progress import progress as progress_bar
from irl_course.utils.validation import check_gamma, check_nonneg, check_positive_int


@dataclass
class ApprenticeshipResult:
    """``w`` the unit weights of the last MDP solved; ``policies`` pi_0 .. pi_n; ``mus`` (n+1, k) their feature
    expectations; ``mixture`` (n+1,) the QP's weights lambda; ``history['t']`` the margin t_i of every
    iteration, ``history['distance']`` |mu_E - mu_bar|_2 after it and ``history['solved_for']`` (n+1, k) the
    weights each of pi_0 .. pi_n was solved for."""

    w: np.ndarray
    policies: list
    mus: np.ndarray
    mixture: np.ndarray
    mu_expert: np.ndarray
    history: dict = field(default_factory=dict)

    @property
    def mu_mixture(self) -> np.ndarray:
        return self.mixture @ self.mus

    def best_policy(self):
        """The single policy the mixture weighs most (Abbeel and Ng's 'pick one by hand' shortcut)."""
        return self.policies[int(np.argmax(self.mixture))]


def projection_step(mu_E: np.ndarray, mu_bar: np.ndarray, mu_new: np.ndarray) -> np.ndarray:
    """The point of the segment [mu_bar, mu_new] nearest mu_E (Abbeel and Ng 2004, section 3.1)."""
    step = mu_new - mu_bar
    sq = float(step @ step)
    if sq == 0.0:
        return mu_bar.copy()
    alpha = np.clip(float(step @ (mu_E - mu_bar)) / sq, 0.0, 1.0)
    return mu_bar + alpha * step


def mixture_weights(mu_E: np.ndarray, mus: np.ndarray) -> np.ndarray:
    """lambda = argmin_{lambda >= 0, sum lambda = 1} |mu_E - lambda @ mus|_2^2 (the convex-combination QP).

    Solved as non-negative least squares (``scipy.optimize.nnls``, an exact active-set method) with the
    equality sum(lambda) = 1 appended as one heavily weighted extra row; the residual of that row is
    below 1e-8 of the scale of mu, and lambda is renormalised afterwards. (SLSQP solves the same QP, but
    some thousand times slower and less precisely on these badly scaled problems.)
    """
    mus = np.asarray(mus, dtype=float)
    n = mus.shape[0]
    if n == 1:
        return np.ones(1)
    rho = 1e4 * max(float(np.abs(mus).max()), float(np.abs(mu_E).max()), 1e-300)
    A = np.vstack([mus.T, np.full(n, rho)])
    b = np.concatenate([mu_E, [rho]])
    lam, _ = nnls(A, b, maxiter=50 * n)
    return lam / lam.sum()


def apprenticeship(env, features, expert, *, solver: Callable, method: str = "projection", iterations: int = 30,
                   epsilon: float = 1e-4, gamma: float = 0.99, episodes: int = 20, max_steps: int | None = None,
                   evaluate: Callable | None = None, seed: int = 0,
                   progress: bool | None = None) -> ApprenticeshipResult:
    """Algorithm 5 with both of Abbeel and Ng's variants.

    ``expert`` is a :class:`Trajectories` (mu_E by Eq. 3.29 with ``features`` and ``gamma``) or an
    array mu_E (k,) computed elsewhere (exactly, on a known model). ``solver(w)`` returns a policy for
    the reward w . phi; ``evaluate(policy)`` its feature expectations (default: ``episodes`` rollouts in
    ``env``). With ``evaluate`` given, ``env`` and ``features`` may be None when ``expert`` is an array.
    """
    if method not in ("projection", "max_margin"):
        raise ValueError(f"method must be 'projection' or 'max_margin', got {method!r}")
    check_positive_int(iterations=iterations, episodes=episodes), check_gamma(gamma), check_nonneg(epsilon=epsilon)
    if isinstance(expert, Trajectories):
        mu_E = feature_expectations(expert, features, gamma)                 # line 1
    else:
        mu_E = np.asarray(expert, dtype=float)
        if mu_E.ndim != 1 or mu_E.size == 0 or not np.all(np.isfinite(mu_E)):
            raise ValueError(f"expert must be a Trajectories or a finite 1-D array mu_E, got shape {mu_E.shape}")
    k = mu_E.size
    if evaluate is None:
        evaluate = sampling_evaluator(env, features, gamma, episodes=episodes, seed=seed, max_steps=max_steps)

    def measure(policy):
        mu = np.asarray(evaluate(policy), dtype=float)
        if mu.shape != (k,):
            raise ValueError(f"evaluate(policy) must return feature expectations of shape ({k},), got {mu.shape}")
        return mu

    rng = np.random.default_rng(seed)
    w = rng.normal(size=k)
    w /= np.linalg.norm(w)
    ws = []
    solved_for = [w.copy()]                  # the weights each policy was solved for (pi_0: the random start)
    policies = [solver(w)]                                                   # line 2: some policy pi_0
    mus = [measure(policies[0])]
    mu_bar = mus[0]
    ts, dists = [], []
    for _ in progress_bar(range(iterations), desc=f"apprenticeship ({method})",
                          disable=None if progress is None else not progress):
        w = mu_E - mu_bar        # line 4: projection: mu_bar from the segment step; max-margin: the QP (Eq. 3.30)
        t = float(np.linalg.norm(w))
        ts.append(t)
        if t <= epsilon:
            dists.append(t)
            break
        w = w / t
        ws.append(w)
        solved_for.append(w)
        policy = solver(w)                                                   # lines 5-6
        mu = measure(policy)                                                 # lines 7-8
        policies.append(policy)
        mus.append(mu)
        if method == "projection":
            mu_bar = projection_step(mu_E, mu_bar, mu)
        else:  # the nearest point of the hull of mu_0 .. mu_i: its distance is the next max margin
            candidate = mixture_weights(mu_E, np.array(mus)) @ np.array(mus)
            if np.linalg.norm(mu_E - candidate) <= np.linalg.norm(mu_E - mu_bar):
                mu_bar = candidate  # (the old point is still in the hull: never accept a worse one)
        dists.append(float(np.linalg.norm(mu_E - mu_bar)))
    mus = np.array(mus)
    lam = mixture_weights(mu_E, mus)
    w_last = ws[-1] if ws else w  # the weights of the last solve (after a stop, w = mu_E - mu_bar ~ 0 says nothing)
    return ApprenticeshipResult(w=np.asarray(w_last), policies=policies, mus=mus, mixture=lam, mu_expert=mu_E,
                                history={"t": np.array(ts), "distance": np.array(dists),
                                         "solved_for": np.array(solved_for).reshape(-1, k),
                                         "w": np.array(ws).reshape(-1, k)})

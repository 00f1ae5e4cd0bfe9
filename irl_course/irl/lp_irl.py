"""Linear-programming IRL (Ng and Russell 2000; thesis section 3.4.2, Eq. 3.25-3.28, Algorithm 4).

Two versions, as in the paper:

* :func:`lp_irl_finite` - the model is known and so is the expert's (deterministic) policy pi_E. The
  expert is optimal for a state reward R (S,) exactly when, for every state s and every other action a,

      (P_{pi_E}(s) - P_a(s)) (I - gamma K P_{pi_E})^{-1} R >= 0                    (Ng & Russell Thm. 3)

  where K = diag(1 - terminal) zeroes the rows of terminal states: a terminal state's reward is collected
  once, not for ever, the convention of ``occupancy``, ``linear_reward_mdp`` and ``policy_evaluation``.

  Among all such R (R = 0 is always one: reward ambiguity), the LP picks the one that makes the
  expert's choice win by the largest total margin, minus an L1 penalty that prefers simple rewards:

      maximise  sum_s min_{a != pi_E(s)} (P_{pi_E}(s) - P_a(s)) (I - gamma K P_{pi_E})^{-1} R  - lambda |R|_1
      s.t.      the constraints above,  |R_s| <= r_max.

* :func:`lp_irl_sampled` - only demonstrations and a simulator: Algorithm 4. The reward is
  R(s) = w . phi(s) with |w_i| <= 1; each iteration solves the MDP for the current w (a pluggable
  ``solver``), measures the new policy's feature expectations mu_j (Eq. 3.27/3.29) and re-solves the LP

      maximise  sum_j p(w . (mu_E - mu_j))    s.t. |w_i| <= 1,     p(x) = min(x, 2x)   (Eq. 3.28)

  where p penalises policies that beat the expert twice as hard as it rewards the expert for beating
  them (Ng & Russell section 5; the thesis' Eq. 3.28 is the plain sum, ``penalty=1``).

Both LPs go to ``scipy.optimize.linprog(method="highs")``; an infeasible or unbounded LP raises
:class:`LPError` instead of returning a meaningless reward.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.optimize import linprog

from irl_course.irl.demonstrations import Trajectories, collect
from irl_course.irl.features import feature_expectations, linear_reward_mdp
from irl_course.tabular.dp import bellman_backup, value_iteration
from irl_course.tabular.mdp import FiniteMDP
from irl_course.utils.progress import progress as progress_bar
from irl_course.utils.validation import check_gamma, check_nonneg, check_positive_int


class LPError(RuntimeError):
    """The linear program has no solution (infeasible) or no finite optimum (unbounded)."""


def solve_lp(c, A_ub, b_ub, bounds, *, what: str) -> np.ndarray:
    """minimise c.x s.t. A_ub x <= b_ub and bounds, by HiGHS; raise :class:`LPError` unless optimal."""
    result = linprog(c, A_ub=A_ub, b_ub=b_ub, bounds=bounds, method="highs")
    if result.status == 2:
        raise LPError(f"{what}: the linear program is infeasible ({result.message})")
    if result.status == 3:
        raise LPError(f"{what}: the linear program is unbounded ({result.message}); bound the reward, e.g. r_max=1")
    if result.status != 0:
        raise LPError(f"{what}: HiGHS stopped without an optimum, status {result.status} ({result.message})")
    return result.x


# -- LP IRL on a known model -----------------------------------------------------------------------
@dataclass
class LPIRLResult:
    """``reward`` (S,) the recovered state reward; ``margins`` (S,) the objective's per-state min margin."""

    reward: np.ndarray
    margins: np.ndarray
    objective: float


def constraint_rows(mdp: FiniteMDP, expert_policy) -> np.ndarray:
    """D (S, A, S): D[s, a] . R = Q^{pi_E}(s, pi_E(s)) - Q^{pi_E}(s, a) up to the factor gamma; the
    rows a = pi_E(s), and all rows of terminal states, are zero.
    D[s, a] = (P_{pi_E}(s) - P_a(s)) (I - gamma K P_{pi_E})^{-1}, where (I - gamma K P_{pi_E})^{-1} R is the
    expert's value with each terminal reward counted once."""
    S, A = mdp.n_states, mdp.n_actions
    if mdp.gamma >= 1.0:
        raise ValueError("lp_irl_finite needs gamma < 1 so that (I - gamma P_pi) is invertible")
    pi = _check_deterministic(expert_policy, S, A)
    P = mdp.P if not mdp.is_sparse else mdp.P_flat.toarray().reshape(S, A, S)
    P_pi = P[np.arange(S), pi]                                      # (S, S)
    live = (~mdp.terminal).astype(float)[:, None]                   # K: a terminal state has no future
    inv = np.linalg.inv(np.eye(S) - mdp.gamma * live * P_pi)        # (I - gamma K P_pi)^{-1}
    return (P_pi[:, None, :] - P) @ inv                             # (S, A, S), all states at once


def lp_irl_finite(mdp: FiniteMDP, expert_policy, *, l1_penalty: float = 0.0, r_max: float | None = 1.0) -> LPIRLResult:
    """Ng and Russell's LP on a known finite MDP; returns the state reward R (S,) that explains
    ``expert_policy`` (an int array (S,)) best. ``r_max=None`` drops the bound (the LP is then unbounded
    and raises :class:`LPError`: the scale of a reward is never identified)."""
    check_nonneg(l1_penalty=l1_penalty)
    if r_max is not None and not r_max > 0:
        raise ValueError(f"r_max must be positive or None, got {r_max!r}")
    S, A = mdp.n_states, mdp.n_actions
    D = constraint_rows(mdp, expert_policy)
    pi = np.asarray(expert_policy)
    others = np.ones((S, A), dtype=bool)
    others[np.arange(S), pi] = False
    s_idx, _ = np.nonzero(others)                                    # one row per (s, a != pi_E(s))
    rows = D[others]                                                 # (S*(A-1), S)
    n = rows.shape[0]
    # variables x = [R (S), t (S), u (S)]; minimise -sum t + lambda sum u
    c = np.concatenate([np.zeros(S), -np.ones(S), np.full(S, float(l1_penalty))])
    Z, I = np.zeros((S, S)), np.eye(S)
    T_sel = np.zeros((n, S))
    T_sel[np.arange(n), s_idx] = 1.0
    A_ub = np.vstack([
        np.hstack([-rows, T_sel, np.zeros((n, S))]),                  # t_s <= D[s, a] R   (the min)
        np.hstack([-rows, np.zeros((n, S)), np.zeros((n, S))]),       # D[s, a] R >= 0     (expert optimal)
        np.hstack([I, Z, -I]),                                        # R <= u
        np.hstack([-I, Z, -I]),                                       # -R <= u
    ])
    b_ub = np.zeros(A_ub.shape[0])
    bound = (None, None) if r_max is None else (-float(r_max), float(r_max))
    bounds = [bound] * S + [(None, None)] * S + [(0, None)] * S
    x = solve_lp(c, A_ub, b_ub, bounds, what="lp_irl_finite")
    R = x[:S]
    margins = np.where(others, np.einsum("sat,t->sa", D, R), np.inf).min(axis=1)
    return LPIRLResult(reward=R, margins=margins, objective=float(-c @ x))


def optimal_actions(mdp: FiniteMDP, reward: np.ndarray, *, tol: float = 1e-6) -> np.ndarray:
    """Mask (S, A) of the actions that are optimal (within ``tol``) under the state reward ``reward``."""
    Phi = np.eye(mdp.n_states)
    m = linear_reward_mdp(mdp, Phi, reward)
    V, _ = value_iteration(m, tol=1e-10)
    Q = bellman_backup(m, V)
    return Q >= Q.max(axis=1, keepdims=True) - tol


# -- Algorithm 4: LP IRL from samples --------------------------------------------------------------
def value_iteration_solver(mdp: FiniteMDP, Phi: np.ndarray, *, tol: float = 1e-8) -> Callable[[np.ndarray], np.ndarray]:
    """The finite-MDP solver for Algorithms 4 and 5: ``solver(w)`` returns the greedy optimal policy
    (int array (S,)) for the reward r(s) = Phi[s] . w. Any other callable ``w -> policy`` (a DQN or
    DDPG trainer on an env wrapped with :class:`~irl_course.irl.reward_wrapper.LinearRewardWrapper`)
    plugs into the same place."""
    def solver(w):
        _, policy = value_iteration(linear_reward_mdp(mdp, Phi, w), tol=tol)
        return policy
    return solver


def sampling_evaluator(env, features, gamma: float, *, episodes: int = 20, seed: int = 0,
                       max_steps: int | None = None) -> Callable:
    """``evaluate(policy) -> mu``: roll the policy out and average Eq. 3.29 over the episodes."""
    calls = [0]

    def evaluate(policy):
        calls[0] += 1
        runs = collect(env, policy, episodes=episodes, seed=seed + 100_003 * calls[0], max_steps=max_steps)
        return feature_expectations(runs, features, gamma)
    return evaluate


@dataclass
class SampledLPResult:
    """What Algorithm 4 learned: the final weights and policy, and one row per iteration in history."""

    w: np.ndarray
    policy: object
    mu_expert: np.ndarray
    policies: list = field(default_factory=list)
    history: dict = field(default_factory=dict)  # "w" (J, k), "mu" (J, k), "gap" (J,) = w.(mu_E - mu_j)


def lp_irl_sampled(env, features, expert_trajectories: Trajectories | np.ndarray, *, solver: Callable,
                   iterations: int = 10, gamma: float = 0.99, penalty: float = 2.0, episodes: int = 20,
                   max_steps: int | None = None, evaluate: Callable | None = None, seed: int = 0,
                   progress: bool | None = None) -> SampledLPResult:
    """Algorithm 4 (Ng and Russell 2000, section 5) with the MDP solved in the loop by ``solver``.

    ``solver(w)`` returns a policy for the reward w . phi; ``evaluate(policy)`` its feature
    expectations (default: ``episodes`` rollouts in ``env``, Eq. 3.29). ``features`` maps a batch of
    observations to (batch, k). ``expert_trajectories`` may also be a NumPy array mu_E (k,) computed
    elsewhere (e.g. from state-action features, :func:`~irl_course.irl.features.state_action_feature_expectations`);
    then pass ``evaluate`` too, and ``env`` and ``features`` may be None.
    """
    check_positive_int(iterations=iterations, episodes=episodes), check_gamma(gamma)
    if isinstance(expert_trajectories, Trajectories):
        mu_E = feature_expectations(expert_trajectories, features, gamma)    # line 2
    elif isinstance(expert_trajectories, np.ndarray):
        mu_E = expert_trajectories.astype(float)
        if mu_E.ndim != 1 or mu_E.size == 0 or not np.all(np.isfinite(mu_E)):
            raise ValueError(f"an expert mu_E must be a finite non-empty 1-D array, got shape {mu_E.shape}")
        if evaluate is None:
            raise ValueError("with an expert mu_E array, pass evaluate(policy) -> mu computed the same way")
    else:
        raise TypeError(f"expert_trajectories must be a Trajectories or a NumPy array mu_E, "
                        f"got {type(expert_trajectories).__name__}")
    if not penalty >= 1:
        raise ValueError(f"penalty must be >= 1 (1: the thesis' Eq. 3.28, 2: Ng and Russell), got {penalty}")
    k = mu_E.size
    if evaluate is None:
        evaluate = sampling_evaluator(env, features, gamma, episodes=episodes, seed=seed, max_steps=max_steps)
    rng = np.random.default_rng(seed)
    w = rng.uniform(-1.0, 1.0, size=k)                                       # line 1
    policies, mus, ws, gaps = [], [], [], []
    for _ in progress_bar(range(iterations), desc="LP IRL", disable=None if progress is None else not progress):
        policy = solver(w)                                                   # line 4
        mu = np.asarray(evaluate(policy), dtype=float)                       # lines 5-6
        if mu.shape != (k,):
            raise ValueError(f"evaluate(policy) must return feature expectations of shape ({k},), got {mu.shape}")
        policies.append(policy)
        mus.append(mu)
        w = sampled_lp_step(mu_E, np.array(mus), penalty)                        # line 7
        ws.append(w)
        gaps.append(float(np.min((mu_E - np.array(mus)) @ w)))
    return SampledLPResult(w=w, policy=solver(w), mu_expert=mu_E, policies=policies,
                           history={"w": np.array(ws), "mu": np.array(mus), "gap": np.array(gaps)})


def sampled_lp_step(mu_E: np.ndarray, mus: np.ndarray, penalty: float = 2.0) -> np.ndarray:
    """maximise sum_j z_j s.t. z_j <= w.(mu_E - mu_j), z_j <= penalty w.(mu_E - mu_j), |w| <= 1."""
    J, k = mus.shape
    diff = mu_E - mus                                                        # (J, k)
    c = np.concatenate([np.zeros(k), -np.ones(J)])
    A_ub = np.vstack([np.hstack([-diff, np.eye(J)]), np.hstack([-penalty * diff, np.eye(J)])])
    x = solve_lp(c, A_ub, np.zeros(2 * J), [(-1.0, 1.0)] * k + [(None, None)] * J, what="lp_irl_sampled")
    return x[:k]


def _check_deterministic(policy, S: int, A: int) -> np.ndarray:
    pi = np.asarray(policy)
    if pi.shape != (S,) or pi.dtype.kind not in "iu":
        raise ValueError(f"expert_policy must be an int array of actions, shape ({S},), got {pi.dtype} {pi.shape}")
    if pi.min() < 0 or pi.max() >= A:
        raise ValueError(f"expert_policy actions must lie in [0, {A - 1}], got range [{pi.min()}, {pi.max()}]")
    return pi

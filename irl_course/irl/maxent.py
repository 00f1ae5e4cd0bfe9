"""Maximum-entropy IRL on a known finite MDP (Ziebart et al. 2008; thesis section 3.4.3 mentions it).

Linear IRL leaves the reward ambiguous (R = 0 explains everything). MaxEnt IRL removes the ambiguity
with a probabilistic model of the demonstrator: among all behaviours that match the expert's feature
counts, take the one of maximum (causal) entropy. That behaviour is the soft-optimal policy of the
reward r(s) = theta . phi(s) over a finite horizon T:

    Q_t(s, a) = r(s) + sum_s' P(s'|s, a) V_{t+1}(s'),    V_T = 0                 (soft Bellman backup)
    V_t(s)    = log sum_a exp Q_t(s, a),                  pi_t(a|s) = exp(Q_t(s, a) - V_t(s))

and theta is fitted by maximum likelihood, whose gradient is the gap between the expert's feature
counts and the model's expected ones:

    grad = Phi^T (D_E - D_theta),    D_theta = sum_{t<T} d_t,   d_{t+1}(s') = sum_{s,a} d_t(s) pi_t(a|s) P(s'|s, a)

(the forward pass: expected state-visitation frequencies). This is the causal form of soft value
iteration (Ziebart 2010); on deterministic dynamics it is the same as the 2008 paper's backward pass,
and unlike that one it does not reward gambling on lucky transitions when the dynamics are stochastic.
The log-likelihood is concave in theta; we maximise it with L-BFGS (its value is
theta . f_E - sum_s d_0(s) V_0(s)). Undiscounted, as in the paper: ``mdp.gamma`` is not used.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize
from scipy.special import logsumexp

from irl_course.irl.demonstrations import Trajectories
from irl_course.irl.features import state_feature_matrix
from irl_course.tabular.mdp import FiniteMDP
from irl_course.utils.validation import check_nonneg, check_positive, check_positive_int


def soft_bellman_backup(mdp: FiniteMDP, reward: np.ndarray, V_next: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One step of the backward pass: Q (S, A) and V (S,) = logsumexp_a Q from V_{t+1}."""
    S, A = mdp.n_states, mdp.n_actions
    Q = reward[:, None] + np.asarray(mdp.P_flat @ V_next).reshape(S, A)
    return Q, logsumexp(Q, axis=1)


def soft_value_iteration(mdp: FiniteMDP, reward: np.ndarray, horizon: int) -> tuple[np.ndarray, np.ndarray]:
    """The time-varying soft-optimal policy pi (T, S, A) and the soft values V_0 (S,) of ``reward`` (S,)."""
    reward = np.asarray(reward, dtype=float)
    if reward.shape != (mdp.n_states,):
        raise ValueError(f"reward must have shape ({mdp.n_states},), got {reward.shape}")
    V = np.zeros(mdp.n_states)
    policy = np.empty((horizon, mdp.n_states, mdp.n_actions))
    for t in range(horizon - 1, -1, -1):                    # backward pass, t = T-1 .. 0
        Q, V = soft_bellman_backup(mdp, reward, V)
        policy[t] = np.exp(Q - V[:, None])
    return policy, V


def expected_visitation(mdp: FiniteMDP, policy: np.ndarray, start: np.ndarray) -> np.ndarray:
    """Forward pass: D = sum_{t<T} d_t (S,) for a time-varying (T, S, A) or stationary (S, A) policy."""
    S = mdp.n_states
    policy = np.asarray(policy, dtype=float)
    if policy.ndim == 2:
        raise ValueError("pass a time-varying policy (T, S, A); for a stationary one use "
                         "np.broadcast_to(pi, (T, S, A))")
    d, total = np.asarray(start, dtype=float), np.zeros(S)
    for t in range(policy.shape[0]):
        total += d
        d = np.asarray(mdp.P_flat.T @ (d[:, None] * policy[t]).ravel())   # d_{t+1} = sum_{s,a} d_t pi_t P
    return total


@dataclass
class MaxEntResult:
    """``theta`` (k,) the weights; ``reward`` (S,) = Phi theta; ``policy`` (T, S, A) soft-optimal;
    ``visitation`` (S,) its expected state-visitation counts; ``history`` the objective and gradient
    norm of every L-BFGS iteration."""

    theta: np.ndarray
    reward: np.ndarray
    policy: np.ndarray
    visitation: np.ndarray
    expert_visitation: np.ndarray
    history: dict = field(default_factory=dict)


def empirical_visitation(mdp: FiniteMDP, trajectories: Trajectories, horizon: int) -> tuple[np.ndarray, np.ndarray]:
    """Expert state-visitation counts over t = 0..T-1 and the empirical start distribution.

    An episode that ended in a terminal state before T is padded by staying there (terminal states
    are absorbing in a FiniteMDP, and the forward pass keeps their probability mass too)."""
    S = mdp.n_states
    counts, start = np.zeros(S), np.zeros(S)
    for i, (obs, _) in enumerate(trajectories):
        states = np.asarray(obs)
        if states.dtype.kind not in "iu" or states.ndim != 1 or states.min() < 0 or states.max() >= S:
            raise ValueError(f"episode {i}: maxent_irl needs integer states in [0, {S - 1}]")
        if states.size < horizon:
            if not mdp.terminal[states[-1]]:
                raise ValueError(f"episode {i} has {states.size} states but the horizon is {horizon}, and it does "
                                 "not end in a terminal state; pass a shorter horizon")
            states = np.concatenate([states, np.full(horizon - states.size, states[-1])])
        np.add.at(counts, states[:horizon], 1.0)
        start[states[0]] += 1.0
    return counts / len(trajectories), start / len(trajectories)


def maxent_irl(mdp: FiniteMDP, features, expert, *, horizon: int | None = None, l2: float = 0.0,
               iterations: int = 200, tol: float = 1e-9, start=None) -> MaxEntResult:
    """Fit r(s) = Phi[s] . theta by maximum (causal) entropy IRL.

    ``features`` is Phi (S, k) or a feature map over integer states. ``expert`` is a
    :class:`Trajectories` of integer states, or an array (S,) of expected visitation counts
    sum_{t<T} Pr(S_t = s) (then ``horizon`` is required and ``start`` defaults to ``mdp.initial``).
    ``horizon`` defaults to the longest episode's number of states. ``l2`` adds -l2/2 |theta|^2.
    """
    check_nonneg(l2=l2), check_positive_int(iterations=iterations), check_positive(tol=tol)
    S = mdp.n_states
    Phi = np.asarray(features, dtype=float) if not callable(features) else state_feature_matrix(features, S)
    if Phi.ndim != 2 or Phi.shape[0] != S or not np.all(np.isfinite(Phi)):
        raise ValueError(f"features must give a finite Phi of shape (S, k) = ({S}, k), got {Phi.shape}")
    if isinstance(expert, Trajectories):
        T = int(expert.lengths.max()) + 1 if horizon is None else horizon
        _check_horizon(T)
        D_E, start_emp = empirical_visitation(mdp, expert, T)
        start = start_emp if start is None else start
    else:
        D_E = np.asarray(expert, dtype=float)
        if D_E.shape != (S,) or not np.all(np.isfinite(D_E)) or np.any(D_E < 0):
            raise ValueError(f"expert must be a Trajectories or non-negative visitation counts of shape ({S},), "
                             f"got shape {D_E.shape}")
        if horizon is None:
            raise ValueError("with expert visitation counts, pass the horizon T they were summed over")
        T = _check_horizon(horizon)
        if abs(D_E.sum() - T) > 1e-6 * T:
            raise ValueError(f"visitation counts over a horizon of {T} must sum to {T}, got {D_E.sum():.6g}")
    start = mdp.initial if start is None else np.asarray(start, dtype=float)
    f_E = Phi.T @ D_E
    history, last = {"objective": [], "grad_norm": []}, {}

    def negative_log_likelihood(theta):
        policy, V0 = soft_value_iteration(mdp, Phi @ theta, T)             # backward pass
        D = expected_visitation(mdp, policy, start)                         # forward pass
        value = start @ V0 - theta @ f_E + 0.5 * l2 * theta @ theta
        grad = Phi.T @ D - f_E + l2 * theta                                 # -(f_E - E[f])
        last.update(theta=theta.copy(), value=value, grad=grad)
        return value, grad

    def record(theta):  # L-BFGS calls this after each iteration, at the point it evaluated last
        value, grad = (last["value"], last["grad"]) if np.array_equal(theta, last["theta"]) \
            else negative_log_likelihood(theta)
        history["objective"].append(-value)
        history["grad_norm"].append(float(np.linalg.norm(grad)))

    res = minimize(negative_log_likelihood, np.zeros(Phi.shape[1]), jac=True, method="L-BFGS-B", callback=record,
                   options={"maxiter": iterations, "gtol": tol, "ftol": 1e-15})
    theta = res.x
    policy, _ = soft_value_iteration(mdp, Phi @ theta, T)
    return MaxEntResult(theta=theta, reward=Phi @ theta, policy=policy,
                        visitation=expected_visitation(mdp, policy, start), expert_visitation=D_E,
                        history={k: np.array(v) for k, v in history.items()})


def _check_horizon(T) -> int:
    if isinstance(T, bool) or not isinstance(T, numbers.Integral) or T < 1:
        raise ValueError(f"horizon must be an integer >= 1, got {T!r}")
    return int(T)

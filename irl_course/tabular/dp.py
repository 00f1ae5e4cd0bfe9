"""Dynamic programming on a known model: policy evaluation, policy iteration, value iteration.

Everything here works on a :class:`~irl_course.tabular.mdp.FiniteMDP` and is vectorised: one sweep
over all states is one matrix-vector product ``P_flat @ V``. The equations are the expectation forms
of the thesis' Eq. 2.6-2.7 (the thesis writes them for one sampled transition; with a model we can
average over all next states exactly):

    Q(s, a)   = R(s, a) + gamma * sum_s' P(s' | s, a) V(s')            (one Bellman backup)
    V^pi(s)   = sum_a pi(a | s) Q^pi(s, a)                               (Bellman expectation)
    V^*(s)    = max_a Q^*(s, a)                                          (Bellman optimality)

Policies: a deterministic policy is an int array (S,) of actions; a stochastic one is an (S, A)
array of probabilities whose rows sum to 1.
"""

from __future__ import annotations

import warnings

import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph
import scipy.sparse.linalg as spla

from irl_course.tabular.mdp import FiniteMDP
from irl_course.utils.validation import check_positive, check_positive_int


def bellman_backup(mdp: FiniteMDP, V: np.ndarray) -> np.ndarray:
    """Q(s, a) = R(s, a) + gamma * sum_s' P(s'|s, a) V(s') for all (s, a) at once; returns (S, A)."""
    V = _check_values(mdp, V)
    V = np.where(mdp.terminal, 0.0, V)  # a terminal state has no future
    return mdp.R + mdp.gamma * (mdp.P_flat @ V).reshape(mdp.n_states, mdp.n_actions)


def greedy_policy(Q: np.ndarray) -> np.ndarray:
    """argmax_a Q(s, a) per state as an int array (S,); ties go to the lowest action index."""
    Q = np.asarray(Q, dtype=float)
    if Q.ndim != 2:
        raise ValueError(f"Q must have shape (S, A), got {Q.shape}")
    return np.argmax(Q, axis=1)


def policy_model(mdp: FiniteMDP, policy) -> tuple:
    """The Markov chain a policy induces: P_pi (S, S) and R_pi (S,).

    P_pi[s, s'] = sum_a pi(a|s) P(s'|s, a) and R_pi[s] = sum_a pi(a|s) R(s, a). P_pi is sparse when
    the MDP is.
    """
    S, A = mdp.n_states, mdp.n_actions
    policy = np.asarray(policy)
    if policy.shape == (S,):
        if not np.issubdtype(policy.dtype, np.integer):
            raise TypeError(f"a deterministic policy must be an int array of actions, got dtype {policy.dtype}")
        if policy.min() < 0 or policy.max() >= A:
            raise ValueError(f"policy actions must lie in [0, {A - 1}], got range [{policy.min()}, {policy.max()}]")
        rows = np.arange(S) * A + policy
        return mdp.P_flat[rows], mdp.R[np.arange(S), policy]
    if policy.shape == (S, A):
        pi = policy.astype(float)
        if np.any(pi < 0) or np.any(np.abs(pi.sum(axis=1) - 1.0) > 1e-6):
            raise ValueError("a stochastic policy (S, A) must have non-negative rows that sum to 1")
        W = sp.csr_array((pi.ravel(), (np.repeat(np.arange(S), A), np.arange(S * A))), shape=(S, S * A))
        return W @ mdp.P_flat, np.sum(pi * mdp.R, axis=1)
    raise ValueError(
        f"policy has shape {policy.shape}; expected ({S},) int actions or ({S}, {A}) probabilities"
    )


def states_that_never_terminate(P_pi, terminal: np.ndarray) -> np.ndarray:
    """Mask (S,) of the states from which the chain P_pi reaches no terminal state, with any probability.

    This is the model's own test of a proper policy (one that terminates from everywhere): a graph
    search backwards from the terminal states along the transitions of positive probability. It does not
    depend on how nearly singular I - P_pi is, which a linear solver cannot tell apart from "improper".
    """
    S = terminal.size
    edges = sp.coo_array(P_pi) if sp.issparse(P_pi) else sp.coo_array(np.asarray(P_pi))
    positive = edges.data > 0
    sources = np.flatnonzero(terminal)
    # reversed graph (s' -> s for every P_pi[s, s'] > 0) plus a virtual node S pointing at each terminal state
    rows = np.concatenate([edges.col[positive], np.full(sources.size, S)])
    cols = np.concatenate([edges.row[positive], sources])
    graph = sp.csr_array((np.ones(rows.size), (rows, cols)), shape=(S + 1, S + 1))
    reached = np.zeros(S + 1, dtype=bool)
    reached[csgraph.breadth_first_order(graph, S, directed=True, return_predecessors=False)] = True
    return ~reached[:S]


def policy_evaluation(mdp: FiniteMDP, policy, *, method: str = "exact", tol: float = 1e-10,
                      max_iter: int = 100_000) -> np.ndarray:
    """V^pi for a deterministic (S,) or stochastic (S, A) policy.

    ``method="exact"`` solves the linear Bellman equations (I - gamma P_pi) V = R_pi over the
    non-terminal states; with gamma = 1 it first checks on the model that the policy is proper (reaches a
    terminal state from every state, :func:`states_that_never_terminate`) and raises ``ValueError`` if not. ``method="iterative"`` repeats the backup V <- R_pi + gamma P_pi V; as in
    :func:`value_iteration`, it stops once the error bound delta * gamma / (1 - gamma) is below ``tol``
    (for gamma = 1, once no value changes by more than ``tol``).
    """
    check_positive(tol=tol), check_positive_int(max_iter=max_iter)
    P_pi, R_pi = policy_model(mdp, policy)
    live = ~mdp.terminal
    V = np.zeros(mdp.n_states)
    if method == "exact" and mdp.gamma == 1.0:
        stuck = states_that_never_terminate(P_pi, mdp.terminal)
        if stuck.any():
            raise ValueError(
                f"with gamma = 1 this policy is improper: from {stuck.sum()} of {mdp.n_states} states (e.g. state "
                f"{int(np.flatnonzero(stuck)[0])}) it never reaches a terminal state, so the Bellman equations "
                "(I - P_pi) V = R_pi have no unique solution there. Mark the goal states terminal=, use a policy "
                "that reaches one from everywhere, or use gamma < 1")
    if method == "exact":
        idx = np.flatnonzero(live)
        P_live = P_pi[idx][:, idx]
        if sp.issparse(P_live):
            lhs = sp.identity(idx.size, format="csc") - mdp.gamma * sp.csc_array(P_live)
            with np.errstate(all="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore", spla.MatrixRankWarning)  # we raise a clearer error below
                solution = spla.spsolve(lhs, R_pi[idx])
            ok = np.all(np.isfinite(solution))
        else:
            try:
                solution = np.linalg.solve(np.eye(idx.size) - mdp.gamma * P_live, R_pi[idx])
                ok = np.all(np.isfinite(solution))
            except np.linalg.LinAlgError:
                ok = False
        if not ok:
            raise ValueError(
                "the Bellman equations for this policy have no unique solution: with gamma = 1 the "
                "policy must reach a terminal state from every state (it is 'improper' otherwise)"
            )
        V[idx] = solution
        return V
    if method == "iterative":
        stop = _stopping_threshold(tol, mdp.gamma)
        for _ in range(max_iter):
            V_new = R_pi + mdp.gamma * (P_pi @ V)
            V_new[~live] = 0.0
            delta = np.max(np.abs(V_new - V))
            V = V_new
            if delta < stop:
                return V
        raise RuntimeError(f"iterative policy evaluation did not converge in {max_iter} sweeps (last change {delta:.3g})")
    raise ValueError(f"method must be 'exact' or 'iterative', got {method!r}")


def value_iteration(mdp: FiniteMDP, *, tol: float = 1e-8, max_iter: int = 100_000,
                    residuals: list | None = None) -> tuple[np.ndarray, np.ndarray]:
    """V^* and a greedy optimal policy by repeated Bellman optimality backups.

    Each sweep sets V(s) <- max_a [R(s, a) + gamma sum_s' P(s'|s, a) V(s')] for every state at once.
    A sweep that moves no value by more than delta leaves |V - V^*| <= delta * gamma / (1 - gamma), so
    for gamma < 1 the loop stops once that bound is below ``tol``: ``tol`` is the accuracy of V. For
    gamma = 1 there is no such bound and it stops when delta < ``tol``.
    Pass a list as ``residuals`` to receive the largest change of every sweep (for convergence plots).
    """
    check_positive(tol=tol), check_positive_int(max_iter=max_iter)   # max_iter=0 ended in an UnboundLocalError
    stop = _stopping_threshold(tol, mdp.gamma)
    V = np.zeros(mdp.n_states)
    for _ in range(max_iter):
        Q = bellman_backup(mdp, V)
        V_new = Q.max(axis=1)
        delta = float(np.max(np.abs(V_new - V)))
        V = V_new
        if residuals is not None:
            residuals.append(delta)
        if delta < stop:
            return V, greedy_policy(bellman_backup(mdp, V))
    raise RuntimeError(
        f"value iteration did not converge in {max_iter} sweeps (last change {delta:.3g}); with gamma = 1 "
        "some states may never reach a terminal state"
    )


def policy_iteration(mdp: FiniteMDP, *, policy=None, max_iter: int = 1_000) -> tuple[np.ndarray, np.ndarray]:
    """V^* and an optimal policy by alternating exact evaluation and greedy improvement.

    Improvement keeps the current action wherever it is already (within 1e-12) as good as the best
    one, so ties cannot make the loop cycle. ``policy`` is the starting policy (default: action 0
    everywhere); with gamma = 1 it must be proper.
    """
    check_positive_int(max_iter=max_iter)
    S = mdp.n_states
    policy = np.zeros(S, dtype=int) if policy is None else np.asarray(policy).copy()
    if policy.shape != (S,) or not np.issubdtype(policy.dtype, np.integer):
        raise ValueError(f"the starting policy must be deterministic, an int array of shape ({S},); got "
                         f"{policy.dtype} {policy.shape}")
    for _ in range(max_iter):
        try:
            V = policy_evaluation(mdp, policy)
        except ValueError as exc:
            raise ValueError(f"{exc}. With gamma = 1, pass policy= a starting policy that reaches a terminal "
                             "state from everywhere (the default, action 0 everywhere, may not)") from None
        Q = bellman_backup(mdp, V)
        best = greedy_policy(Q)
        keep = Q[np.arange(S), policy] >= Q[np.arange(S), best] - 1e-12
        new_policy = np.where(keep, policy, best)
        if np.array_equal(new_policy, policy):
            return V, policy
        policy = new_policy
    raise RuntimeError(f"policy iteration did not stabilise in {max_iter} iterations")


def state_distributions(mdp: FiniteMDP, policy, horizon: int, *, start=None) -> np.ndarray:
    """Pr(S_t = s) for t = 0..horizon under ``policy``, as a (horizon + 1, S) array.

    Row t is d_t = d_{t-1} P_pi, starting from ``start`` (default: the MDP's initial distribution).
    Terminal states are absorbing, so d_t[goal] is the probability of having reached the goal by t.
    """
    if horizon < 0:
        raise ValueError(f"horizon must be >= 0, got {horizon}")
    P_pi, _ = policy_model(mdp, policy)
    d = np.zeros((horizon + 1, mdp.n_states))
    d[0] = mdp.initial if start is None else np.asarray(start, dtype=float)
    if start is not None and np.shape(start) != (mdp.n_states,):
        raise ValueError(f"start must be a distribution of shape ({mdp.n_states},), got shape {np.shape(start)}")
    for t in range(horizon):
        d[t + 1] = P_pi.T @ d[t]  # d_t P_pi, written as P_pi^T d_t so sparse P_pi works too
    return d


def _stopping_threshold(tol: float, gamma: float) -> float:
    """Largest sweep change delta that guarantees |V - V_true| <= delta gamma / (1 - gamma) <= tol."""
    return tol * (1.0 - gamma) / gamma if 0.0 < gamma < 1.0 else tol


def _check_values(mdp: FiniteMDP, V) -> np.ndarray:
    V = np.asarray(V, dtype=float)
    if V.shape != (mdp.n_states,):
        raise ValueError(f"V must have shape ({mdp.n_states},), got {V.shape}")
    return V

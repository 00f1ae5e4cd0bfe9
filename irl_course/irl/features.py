"""Features for linear rewards R(s) = w . phi(s), and discounted feature expectations (thesis Eq. 3.29).

A feature map here is a plain callable that takes a batch of observations (first axis = batch) and
returns an array (batch, k). Two are built in: :func:`one_hot` for discrete states (the CliffWalking
features of thesis section 8.1.1) and :func:`gaussian_rbf`, Gaussian bumps on a grid over a box
(thesis Eq. 8.1).

Feature expectations, Eq. 3.29, are mu = E[sum_t gamma^t phi(s_t)]. From demonstrations they are an
average over episodes (:func:`feature_expectations`); on a known finite MDP they are exact, through
the discounted state occupancy (:func:`occupancy`):

    d = mu_0 + gamma P_pi^T d    =>    d = (I - gamma P_pi^T)^{-1} mu_0,      mu = Phi^T d.

Convention for episodes that end: the sum runs over s_0 .. s_T, so a terminal state counts once
(rows of terminal states are zeroed in P_pi). :func:`linear_reward_mdp` builds the FiniteMDP whose
values are exactly V^pi(s_0) = w . mu^pi under this convention.
"""

from __future__ import annotations

import numbers
import warnings

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from irl_course.irl.demonstrations import Trajectories
from irl_course.tabular.dp import policy_model
from irl_course.tabular.mdp import FiniteMDP


# -- feature maps ---------------------------------------------------------------------------------
def one_hot(n: int):
    """phi(s) = e_s, the s-th unit vector of length ``n``, for integer states 0..n-1 (batched)."""
    if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 1:
        raise ValueError(f"one_hot needs a positive number of states, got {n!r}")
    eye = np.eye(int(n))

    def phi(states):
        s = np.asarray(states)
        if s.dtype.kind not in "iu":
            raise TypeError(f"one_hot features need integer states, got dtype {s.dtype}")
        if s.size and (s.min() < 0 or s.max() >= n):
            raise ValueError(f"states must lie in [0, {n - 1}], got range [{s.min()}, {s.max()}]")
        return eye[s]

    phi.n_features = int(n)
    return phi


def gaussian_rbf(low, high, n: int | tuple, *, sigma: float | None = None):
    """Gaussian bumps exp(-|x - c_i|^2 / (2 sigma^2)) with centres c_i on a regular grid over the box
    [low, high] (thesis Eq. 8.1 for one dimension; it writes a normal density, whose constant factor
    only rescales w, so here every bump peaks at 1). ``n`` centres per dimension (an int or one per
    dimension); ``sigma`` is the standard deviation, by default the spacing of the centres. Distances
    are measured in box units scaled to [0, 1] per dimension, so position and velocity weigh alike.
    """
    low, high = np.atleast_1d(np.asarray(low, dtype=float)), np.atleast_1d(np.asarray(high, dtype=float))
    if low.shape != high.shape or low.ndim != 1 or np.any(high <= low) or not np.all(np.isfinite(low + high)):
        raise ValueError(f"low and high must be finite 1-D arrays of one shape with high > low, got {low} and {high}")
    d = low.size
    counts = np.broadcast_to(np.asarray(n, dtype=int), (d,))
    if np.any(counts < 1):
        raise ValueError(f"n must be >= 1 per dimension, got {n}")
    axes = [np.linspace(0.0, 1.0, c) if c > 1 else np.array([0.5]) for c in counts]
    centres = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, d)  # (k, d) in unit box
    if sigma is None:
        sigma = 1.0 / max(int(counts.max()) - 1, 1)
    if not sigma > 0:
        raise ValueError(f"sigma must be positive, got {sigma}")

    def phi(x):
        x = np.asarray(x, dtype=float)
        if x.shape[-1:] != (d,) and not (d == 1 and x.ndim <= 1):
            raise ValueError(f"gaussian_rbf over a {d}-D box needs observations of shape (..., {d}), got {x.shape}")
        if d == 1 and x.shape[-1:] != (1,):
            x = x[..., None]
        u = (x - low) / (high - low)
        sq = np.sum((u[..., None, :] - centres) ** 2, axis=-1)
        return np.exp(-sq / (2.0 * sigma ** 2))

    phi.n_features = int(centres.shape[0])
    phi.centres = low + centres * (high - low)
    return phi


def evaluate_features(features, observations, *, what: str = "features") -> np.ndarray:
    """Call a feature map on a batch and insist on a finite (batch, k) float array."""
    observations = np.asarray(observations)
    out = np.asarray(features(observations), dtype=float)
    n = observations.shape[0]
    if out.ndim != 2 or out.shape[0] != n:
        raise ValueError(f"{what} must map a batch of {n} observations to an array ({n}, k), got shape {out.shape}")
    if not np.all(np.isfinite(out)):
        raise ValueError(f"{what} returned NaN or infinite values")
    return out


def state_feature_matrix(features, n_states: int) -> np.ndarray:
    """Phi (S, k): row s is phi(s), for a feature map over integer states."""
    return evaluate_features(features, np.arange(n_states))


# -- feature expectations -------------------------------------------------------------------------
def feature_expectations(trajectories: Trajectories, features, gamma: float) -> np.ndarray:
    """mu = 1/m sum_i sum_{t=0}^{T_i} gamma^t phi(s_t^(i)) over the m episodes (Eq. 3.29), shape (k,)."""
    if not isinstance(trajectories, Trajectories):
        raise TypeError(f"trajectories must be a Trajectories, got {type(trajectories).__name__}")
    gamma = _check_gamma(gamma)
    phi = evaluate_features(features, trajectories.observations)
    discount = gamma ** trajectories.time_steps()
    return (discount @ phi) / trajectories.n_episodes


def state_action_feature_expectations(trajectories: Trajectories, features, gamma: float) -> np.ndarray:
    """mu = 1/m sum_i sum_{t=0}^{T_i - 1} gamma^t phi(s_t^(i), a_t^(i)), shape (k,): Eq. 3.29 for features of a
    state and the action taken in it (the Pendulum's torque u^2, thesis section 8.1.3). ``features`` maps a
    batch (observations (n, ...), actions (n, ...)) to (n, k). The last state of each episode, where no action
    is taken, does not count."""
    if not isinstance(trajectories, Trajectories):
        raise TypeError(f"trajectories must be a Trajectories, got {type(trajectories).__name__}")
    gamma = _check_gamma(gamma)
    acting = np.ones(trajectories.observations.shape[0], dtype=bool)
    acting[trajectories.obs_starts() + trajectories.lengths] = False        # s_T of each episode takes no action
    obs, actions = trajectories.observations[acting], trajectories.actions
    phi = np.asarray(features(obs, actions), dtype=float)
    if phi.ndim != 2 or phi.shape[0] != actions.shape[0]:
        raise ValueError(f"features(observations, actions) must map {actions.shape[0]} pairs to an array "
                         f"({actions.shape[0]}, k), got shape {phi.shape}")
    if not np.all(np.isfinite(phi)):
        raise ValueError("features(observations, actions) returned NaN or infinite values")
    discount = gamma ** trajectories.time_steps()[acting]
    return (discount @ phi) / trajectories.n_episodes


def occupancy(mdp: FiniteMDP, policy, *, start=None) -> np.ndarray:
    """Discounted state occupancy d(s) = sum_t gamma^t Pr(S_t = s), shape (S,), solved exactly.

    Solves (I - gamma P_pi^T) d = mu_0 with the rows of terminal states zeroed (a terminal state
    counts once). ``start`` is mu_0, by default ``mdp.initial``. ``policy`` is (S,) int or (S, A).
    """
    S = mdp.n_states
    mu0 = mdp.initial if start is None else np.asarray(start, dtype=float)
    if mu0.shape != (S,):
        raise ValueError(f"start must be a distribution of shape ({S},), got {mu0.shape}")
    P_pi, _ = policy_model(mdp, policy)
    keep = (~mdp.terminal).astype(float)
    if sp.issparse(P_pi):
        M = sp.csc_array(sp.identity(S, format="csc") - mdp.gamma * (sp.diags_array(keep) @ P_pi).T)
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            d = spla.spsolve(M, mu0)
    else:
        try:
            d = np.linalg.solve(np.eye(S) - mdp.gamma * (keep[:, None] * P_pi).T, mu0)
        except np.linalg.LinAlgError:
            d = np.full(S, np.nan)
    if not np.all(np.isfinite(d)):
        raise ValueError("the occupancy is infinite: with gamma = 1 the policy must reach a terminal state "
                         "from every start state")
    return d


def exact_feature_expectations(mdp: FiniteMDP, policy, Phi: np.ndarray, *, start=None) -> np.ndarray:
    """mu^pi = Phi^T d^pi exactly (Eq. 3.29 in expectation), shape (k,)."""
    Phi = _check_phi(mdp, Phi)
    return Phi.T @ occupancy(mdp, policy, start=start)


def linear_reward_mdp(mdp: FiniteMDP, Phi: np.ndarray, w: np.ndarray) -> FiniteMDP:
    """The MDP with reward r(s) = Phi[s] . w collected in every state visited, terminal ones once.

    In FiniteMDP's (s, a) convention: R(s, a) = r(s) + gamma sum_{s' terminal} P(s'|s, a) r(s'), so
    that V^pi(s_0) = w . mu^pi exactly, with mu^pi from :func:`exact_feature_expectations`.
    """
    Phi = _check_phi(mdp, Phi)
    w = np.asarray(w, dtype=float)
    if w.shape != (Phi.shape[1],):
        raise ValueError(f"w must have shape ({Phi.shape[1]},) to match {Phi.shape[1]} features, got {w.shape}")
    if not np.all(np.isfinite(w)):
        raise ValueError("w contains NaN or infinite weights")
    r = Phi @ w
    S, A = mdp.n_states, mdp.n_actions
    R = np.repeat(r[:, None], A, axis=1)
    if mdp.terminal.any():
        R = R + mdp.gamma * np.asarray(mdp.P_flat @ np.where(mdp.terminal, r, 0.0)).reshape(S, A)
    P = mdp.P_flat if mdp.is_sparse else mdp.P
    return FiniteMDP(P, R, mdp.gamma, terminal=mdp.terminal, initial=mdp.initial, grid_shape=mdp.grid_shape)


def _check_phi(mdp: FiniteMDP, Phi) -> np.ndarray:
    Phi = np.asarray(Phi, dtype=float)
    if Phi.ndim != 2 or Phi.shape[0] != mdp.n_states:
        raise ValueError(f"Phi must have shape (S, k) = ({mdp.n_states}, k), one row per state, got {Phi.shape}")
    if not np.all(np.isfinite(Phi)):
        raise ValueError("Phi contains NaN or infinite values")
    return Phi


def _check_gamma(gamma) -> float:
    if isinstance(gamma, bool) or not isinstance(gamma, numbers.Real) or not 0.0 <= float(gamma) <= 1.0:
        raise ValueError(f"gamma must be a number in [0, 1], got {gamma!r}")
    return float(gamma)

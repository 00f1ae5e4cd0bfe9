"""A probabilistic movement primitive (ProMP) for the meat-hook task: the classical learning-from-demonstration
baseline of chapter 11.

Before any reward is learned, a robotics engineer would ask: why not fit the demonstrations directly and
replay a generalised copy? A ProMP (Paraschos, Daniel, Peters & Neumann 2013, "Probabilistic movement
primitives", NIPS) does that. Each demonstration is a curve y(z) over a phase z in [0, 1] (0 at the table,
1 at the hook); every curve is written as a weighted sum of K fixed bump functions of the phase, so a
demonstration becomes a weight vector, and the set of demonstrations becomes a Gaussian over weight vectors.
A new movement is that Gaussian conditioned on what the new situation demands - here, the robot's own
start at z = 0 and the hook tip at z = 1 - and its mean is the path to execute. The dynamic movement
primitive (Ijspeert, Nakanishi, Hoffmann, Pastor & Schaal 2013, "Dynamical movement primitives", Neural
Computation) is the other classical answer: a stable second-order attractor towards the goal with a learned
forcing term; it generalises to a new start and goal by construction but learns from one demonstration at a
time, and carries no notion of the spread between demonstrations that a ProMP keeps in its covariance.

The model, top to bottom (D = 3 coordinates of the hanging point, K basis functions, shapes in brackets):

* basis: Gaussian bumps b_k(z) = exp(-(z - c_k)^2 / (2 h^2)), centres c_k evenly spaced on [-0.1, 1.1],
  width h the spacing; normalised, phi_k(z) = b_k(z) / sum_j b_j(z), so they sum to 1 at every phase (a
  constant path is exactly representable) - :func:`basis` gives Phi (T, K) for T phases. The centres run
  past both ends because a normalised basis flattens out beyond its outermost centre: with centres on
  [0, 1] a smooth test curve was off by 2.0 mm at its ends (K = 15), with the 0.1 margin by 0.15 mm;
* per-demonstration fit: demonstration i, with T_i points at phases z_t = t / (T_i - 1) (the shipped
  demonstrations are resampled to equal steps along their path, so time index and progress agree), gets
  the ridge-regression weights W_i = (Phi^T Phi + lambda I)^-1 Phi^T Y_i, (K, D) - one column per coordinate;
* distribution: w_i = vec(W_i) (D K,), coordinate-major ([x weights, y weights, z weights]);
  mu_w = mean_i w_i, Sigma_w = cov_i(w_i) + epsilon I. With 10 demonstrations the sample covariance has
  rank <= 9 in D K = 120 dimensions; epsilon keeps it invertible and lets conditioning move weights the
  demonstrations never varied;
* observation model: y(z) = Psi(z)^T w + noise, Psi(z)^T = I_D (x) phi(z)^T (D, D K), noise ~ N(0, sigma_y^2 I);
* conditioning on y(z*) = y* (Paraschos et al. 2013, §2.2, "modulation of via-points, final positions or
  velocities by conditioning"; ordinary Gaussian conditioning), for one or several phases at once:
  L = Sigma_w Psi (sigma_y^2 I + Psi^T Sigma_w Psi)^-1;  mu_w' = mu_w + L (y* - Psi^T mu_w);
  Sigma_w' = Sigma_w - L Psi^T Sigma_w.

Executing it (:func:`rollout_promp`): condition on (z = 0, start) and (z = 1, hook tip), evaluate the mean
path on a fine phase grid, and resample it by arc length to equal steps of at most 0.02 m
(:func:`~irl_course.robot.trajectory_metrics.resample_by_arclength`), so every step is one action of the
env (thesis Table 8.2: actions in [-0.02, 0.02]^3 m). Timing is therefore not learned: the primitive moves
at the env's full step length all the way, as the demonstrations (resampled the same way) do.
:class:`ProMPPolicy` wraps it as an ``obs -> action`` policy for :class:`TCPMeatHookEnv`, tracking the path
closed-loop as :class:`~irl_course.robot.envs.meat_hook_env.ExpertReplay` tracks a demonstration.
:func:`irl_course.capstone.methods.imitation.evaluate_promp` measures it on unseen starts the way chapter 11 measures every learned policy.

Choosing epsilon (measured; K = 40, seeds 0-4 of ``capstone.methods.imitation.evaluate_promp``, 100 starts). The correlations
between where a demonstration starts and the rest of its path are estimated from 10 samples, so they are
noisy, and conditioning on a start follows them. With epsilon = 1e-6 m^2 (a 1 mm prior per weight) a start
2 cm above the human mean bent the whole path 16 cm away from every demonstration (discrete Fréchet), and
one 15 cm off took 105 steps (the env allows 75). A larger epsilon is a prior that the offset is made up
locally, by the bumps near z = 0: with 1e-6 / 1e-5 / 1e-4 / 1e-3 the mean Fréchet distance to the nearest
demonstration on the evaluation starts was 3.7 / 2.9 / 2.5 / 2.3 cm, all 100 episodes succeeded each time,
and the 15 cm-off start took 105 / 86 / 66 / 62 steps. The default, 1e-4 (1 cm, the order of the
demonstrations' own spread), keeps their correlations in play without letting them run away; 1e-3 is
nearly an isotropic prior, "the mean path with the start offset blended out". Those starts are the ones
chapter 11's grid evaluates on, so the choice was checked afterwards on held-out starts (seeds 100-102, 60
starts): 4.3 / 3.2 / 2.8 / 2.4 cm for 1e-6 / 1e-5 / 1e-4 / 1e-3, every episode a success, the same ranking.

What it is not: a ProMP knows nothing of rewards, viapoints or obstacles. Asked for a new goal it bends the
demonstrations' shape towards it; asked to avoid something the demonstrations never avoided, it cannot. That
is what inverse RL offers over it - a reward that transfers - at the price of an RL problem to solve.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np

from irl_course.robot import trajectory_metrics as tm
from irl_course.robot.envs.meat_hook_task import GOAL, MAX_STEPS, STEP_SIZE

N_BASIS = 40            # basis functions per coordinate (the 5 cm vertical descent is ~5% of the phase)
RIDGE = 1e-6            # lambda of the per-demonstration ridge regression
COV_REG = 1e-4          # epsilon added to the weight covariance (m^2: 1 cm standard deviation per weight; why below)
SIGMA_Y = 1e-4          # observation noise of a conditioned point (m): 0.1 mm, i.e. "pass through it"
PHASE_GRID = 400        # phases at which the conditioned mean is evaluated before resampling by arc length
BASIS_MARGIN = 0.1      # basis centres span [-0.1, 1.1] in phase (see the module docstring)


@dataclass(frozen=True)
class ProMP:
    """A fitted (or conditioned) ProMP over D-dimensional paths.

    ===========  ==============  ===================================================================
    field        shape           meaning
    ===========  ==============  ===================================================================
    centres      (K,)            basis centres c_k on the phase axis, [-0.1, 1.1]
    width        float           basis width h (the centres' spacing)
    mean         (D K,)          mu_w, coordinate-major: ``mean.reshape(D, K)[d]`` weights coordinate d
    cov          (D K, D K)      Sigma_w (with the regulariser)
    weights      (n, D K)        the per-demonstration ridge weights w_i it was fitted from
    ridge        float           lambda of the fit
    ===========  ==============  ===================================================================
    """

    centres: np.ndarray
    width: float
    mean: np.ndarray
    cov: np.ndarray
    weights: np.ndarray
    ridge: float

    @property
    def n_basis(self) -> int:
        return len(self.centres)

    @property
    def dim(self) -> int:
        return len(self.mean) // len(self.centres)


# -- the basis ---------------------------------------------------------------------------------------------
def basis(z, centres, width: float) -> np.ndarray:
    """Phi (T, K): the normalised Gaussian basis phi_k(z_t) = b_k(z_t) / sum_j b_j(z_t) at phases ``z`` (T,)."""
    z = np.atleast_1d(np.asarray(z, dtype=float))
    logb = -0.5 * ((z[:, None] - centres[None, :]) / width) ** 2     # log b_k(z), (T, K)
    b = np.exp(logb - logb.max(axis=1, keepdims=True))              # shifted: same ratios, no underflow
    return b / b.sum(axis=1, keepdims=True)


def _check_paths(paths) -> list[np.ndarray]:
    if isinstance(paths, np.ndarray) and paths.ndim == 2:
        raise ValueError("fit_promp needs a list of demonstrations, each a (T, D) array; got one (T, D) array - "
                         "wrap it in a list (and give at least 2, to have a covariance)")
    try:
        out = [np.asarray(p, dtype=float) for p in paths]
    except (TypeError, ValueError) as err:
        raise ValueError(f"paths must be a list of (T, D) arrays of numbers: {err}") from None
    if len(out) < 2:
        raise ValueError(f"fit_promp needs at least 2 demonstrations to estimate a covariance, got {len(out)}")
    for i, p in enumerate(out):
        if p.ndim != 2 or len(p) < 2:
            raise ValueError(f"demonstration {i} must be a (T, D) array with T >= 2 points, got shape {p.shape}")
        if p.shape[1] != out[0].shape[1]:
            raise ValueError(f"demonstration {i} has {p.shape[1]} coordinates, demonstration 0 has "
                             f"{out[0].shape[1]}: all must have the same D")
        if not np.all(np.isfinite(p)):
            raise ValueError(f"demonstration {i} contains NaN or infinite values")
    return out


def _positive(x, name: str, *, zero_ok: bool = False) -> float:
    try:
        x = float(x)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {x!r}") from None
    if not np.isfinite(x) or x < 0 or (x == 0 and not zero_ok):
        raise ValueError(f"{name} must be a {'non-negative' if zero_ok else 'positive'} finite number, got {x}")
    return x


# -- learning: ridge weights per demonstration, a Gaussian over them ---------------------------------------
def fit_promp(paths: Sequence, *, n_basis: int = N_BASIS, ridge: float = RIDGE, cov_reg: float = COV_REG) -> ProMP:
    """Fit a ProMP to demonstrations ``paths`` (n >= 2 arrays (T_i, D), metres; lengths may differ).

    Demonstration i is put on the phase grid z_t = t / (T_i - 1); its weights are the ridge solution
    W_i = (Phi^T Phi + ``ridge`` I)^-1 Phi^T Y_i (K, D); the ProMP is their mean and covariance plus
    ``cov_reg`` I. ``n_basis`` >= 2 bumps per coordinate, evenly spaced on [-0.1, 1.1]."""
    demos = _check_paths(paths)
    if isinstance(n_basis, (bool, np.bool_)) or not isinstance(n_basis, (int, np.integer)) or n_basis < 2:
        raise ValueError(f"n_basis must be an integer >= 2, got {n_basis!r}")
    ridge = _positive(ridge, "ridge", zero_ok=True)
    cov_reg = _positive(cov_reg, "cov_reg")
    K = int(n_basis)
    centres = np.linspace(-BASIS_MARGIN, 1.0 + BASIS_MARGIN, K)
    width = centres[1] - centres[0]
    W = []
    for y in demos:
        Phi = basis(np.linspace(0.0, 1.0, len(y)), centres, width)                     # (T_i, K)
        A = Phi.T @ Phi + ridge * np.eye(K)
        W.append(np.linalg.solve(A, Phi.T @ y).T.reshape(-1))                          # ridge, vec(W_i^T)
    W = np.stack(W)                                                                    # (n, D K)
    mean = W.mean(axis=0)                                                              # mu_w
    cov = np.cov(W, rowvar=False) + cov_reg * np.eye(W.shape[1])                       # Sigma_w + eps I
    return ProMP(centres, width, mean, cov, W, ridge)


def _observation_matrix(promp: ProMP, z) -> np.ndarray:
    """Psi^T (D m, D K) for m phases: y stacked coordinate-major, [x(z_1..z_m), y(...), z(...)] = Psi^T w."""
    return np.kron(np.eye(promp.dim), basis(z, promp.centres, promp.width))


# -- conditioning (Paraschos et al. 2013, §2.2) ------------------------------------------------------------
def condition(promp: ProMP, z, point, *, sigma_y: float = SIGMA_Y) -> ProMP:
    """The ProMP conditioned on passing through ``point`` at phase ``z``: a new :class:`ProMP`.

    ``z``: a phase in [0, 1] or m of them (m,); ``point``: (D,) or (m, D), metres; ``sigma_y``: the
    standard deviation (m) of the observation noise, how closely the mean must pass (0.1 mm by default).
    All m points are conditioned on jointly, in one Gaussian update."""
    z = np.atleast_1d(np.asarray(z, dtype=float))
    if z.ndim != 1 or not np.all(np.isfinite(z)) or np.any((z < 0) | (z > 1)):
        raise ValueError(f"the phase z must be a number or 1-D array of numbers in [0, 1], got {z!r}")
    y = np.asarray(point, dtype=float)
    if y.ndim == 1:
        y = y[None]
    if y.shape != (len(z), promp.dim) or not np.all(np.isfinite(y)):
        raise ValueError(f"point must be {len(z)} finite point(s) of {promp.dim} coordinates, shape "
                         f"({promp.dim},) or ({len(z)}, {promp.dim}), got shape {np.shape(point)}")
    sigma_y = _positive(sigma_y, "sigma_y")
    H = _observation_matrix(promp, z)                                      # Psi^T, (D m, D K)
    y_star = y.T.reshape(-1)                                               # coordinate-major, like H
    S = sigma_y**2 * np.eye(len(y_star)) + H @ promp.cov @ H.T             # sigma_y^2 I + Psi^T Sigma_w Psi
    L = np.linalg.solve(S, H @ promp.cov).T                                # Sigma_w Psi S^-1 (S symmetric)
    mean = promp.mean + L @ (y_star - H @ promp.mean)                      # mu_w'
    cov = promp.cov - L @ H @ promp.cov                                    # Sigma_w'
    return replace(promp, mean=mean, cov=0.5 * (cov + cov.T))              # symmetric to rounding


# -- reading it out ----------------------------------------------------------------------------------------
def mean_path(promp: ProMP, n_steps: int = 100) -> np.ndarray:
    """The mean path Phi mu_w at ``n_steps`` >= 2 evenly spaced phases 0 .. 1: shape (n_steps, D)."""
    if isinstance(n_steps, (bool, np.bool_)) or not isinstance(n_steps, (int, np.integer)) or n_steps < 2:
        raise ValueError(f"n_steps must be an integer >= 2, got {n_steps!r}")
    Phi = basis(np.linspace(0.0, 1.0, int(n_steps)), promp.centres, promp.width)
    return Phi @ promp.mean.reshape(promp.dim, -1).T


def path_std(promp: ProMP, n_steps: int = 100) -> np.ndarray:
    """The standard deviation of each coordinate of the path at the phases of :func:`mean_path`:
    sqrt(diag(Psi^T Sigma_w Psi)), shape (n_steps, D) - the band the demonstrations (or a conditioned
    ProMP) leave around the mean."""
    mean_path(promp, n_steps)                                              # same checks
    Phi = basis(np.linspace(0.0, 1.0, int(n_steps)), promp.centres, promp.width)
    D, K = promp.dim, promp.n_basis
    blocks = promp.cov.reshape(D, K, D, K)[np.arange(D), :, np.arange(D), :]  # Sigma_w's (K, K) block of each d
    var = np.einsum("tk,dkj,tj->td", Phi, blocks, Phi)
    return np.sqrt(np.maximum(var, 0.0))


# -- executing it in the env -------------------------------------------------------------------------------
def rollout_promp(promp: ProMP, start, goal=GOAL, *, step: float = STEP_SIZE, sigma_y: float = SIGMA_Y,
                  phase_grid: int = PHASE_GRID) -> np.ndarray:
    """A path (S + 1, D) from ``start`` to ``goal`` in equal steps of at most ``step`` metres: the ProMP
    conditioned on (z = 0, start) and (z = 1, goal), its mean path on ``phase_grid`` phases, resampled by
    arc length. The first point is ``start`` and the last ``goal`` (each to within ~sigma_y)."""
    start = np.asarray(start, dtype=float)
    goal = np.asarray(goal, dtype=float)
    step = _positive(step, "step")
    conditioned = condition(promp, [0.0, 1.0], np.stack(np.broadcast_arrays(start, goal)), sigma_y=sigma_y)
    return tm.resample_by_arclength(mean_path(conditioned, phase_grid), step)


def promp_actions(path, *, step: float = STEP_SIZE) -> np.ndarray:
    """The actions (S, D) that walk ``path`` (S + 1, D) open-loop in the env: a_t = P_{t+1} - P_t. Raises
    ``ValueError`` if a step is longer than ``step`` (the env would clip it and the walk would drift)."""
    path = tm.as_trajectory(path, "path", min_points=2)
    actions = np.diff(path, axis=0)
    lengths = np.linalg.norm(actions, axis=1)
    if np.any(lengths > step * (1 + 1e-9)):
        k = int(np.argmax(lengths))
        raise ValueError(f"step {k} of the path is {lengths[k]:.4f} m, longer than the action limit {step} m: "
                         "resample it first (trajectory_metrics.resample_by_arclength)")
    return actions


class ProMPPolicy:
    """The ProMP as a policy ``obs -> action`` for the meat-hook env. At an episode's first step (t / T = 0
    in the observation) it plans :func:`rollout_promp` from the observed position to ``goal``; at step t it
    moves towards point t + 1 of that path, ``clip(path[t + 1] - P_t, -0.02, 0.02)``, and holds still after
    the path's end (as :class:`~irl_course.robot.envs.meat_hook_env.ExpertReplay` does)."""

    def __init__(self, promp: ProMP, goal=GOAL, *, max_steps: int = MAX_STEPS, **rollout_kwargs):
        self.promp, self.goal, self.max_steps = promp, np.asarray(goal, dtype=float), int(max_steps)
        self.rollout_kwargs = rollout_kwargs
        self.path: np.ndarray | None = None

    def __call__(self, obs) -> np.ndarray:
        obs = np.asarray(obs, dtype=float)
        t = int(round(obs[-1] * self.max_steps))
        if t == 0 or self.path is None:
            self.path = rollout_promp(self.promp, obs[:3], self.goal, **self.rollout_kwargs)
        target = self.path[min(t + 1, len(self.path) - 1)]
        return np.clip(target - obs[:3], -STEP_SIZE, STEP_SIZE).astype(np.float32)




__all__ = ["ProMP", "basis", "fit_promp", "condition", "mean_path", "path_std", "rollout_promp", "promp_actions",
           "ProMPPolicy"]

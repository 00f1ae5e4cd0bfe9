"""Linear IRL with a deep RL agent in the loop: the thesis's Pendulum and MountainCar experiments (section 8.1).

On a finite MDP the inner step of Algorithms 4 and 5 ("solve the MDP for the reward w . phi") is value
iteration. Here it is a deep RL run on the environment wrapped with
:class:`~irl_course.irl.reward_wrapper.LinearRewardWrapper`, and feature expectations are measured by rolling
the new policy out (Eq. 3.29). The pieces, top to bottom:

* features: the Pendulum's phi(s, a) = [theta^2, theta_dot^2, u^2] (thesis section 8.1.3; its true reward,
  Eq. 8.2, is w . phi with w = [-1, -0.1, -0.001]) and MountainCar's N Gaussian bumps over the position
  (Eq. 8.1);
* the MountainCar expert: an energy-pumping heuristic (push in the direction the car moves);
* solvers ``solver(w) -> policy``: SAC (:func:`irl_course.deep.sac.sac`) and DQN (:func:`irl_course.deep.dqn.dqn`)
  trained on the wrapped env;
* :func:`rollout_evaluator`: ``evaluate(policy) -> mu`` that also records the policy's true return;
* :func:`continuous_irl`: run Algorithm 4 (``method="lp"``) or 5 (``"projection"``, ``"max_margin"``) with them,
  then measure the policy trained on the recovered reward on the true reward; :func:`pendulum_irl` and
  :func:`mountaincar_irl` are the two experiments with their defaults.

The reward of one transition is computed from the state the agent leaves (and the action), as Gymnasium's
Pendulum does for its own reward; so the feature expectations here sum over s_0 .. s_{T-1}, and w . mu is the
wrapped env's discounted return (:func:`expert_feature_expectations`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import gymnasium as gym
import numpy as np
import torch

from irl_course.irl.apprenticeship import apprenticeship
from irl_course.irl.demonstrations import Trajectories, collect
from irl_course.irl.features import gaussian_rbf, state_action_feature_expectations
from irl_course.irl.lp_irl import lp_irl_sampled
from irl_course.irl.reward_wrapper import LinearRewardWrapper
from irl_course.utils.envs import evaluate_policy

# -- features -------------------------------------------------------------------------------------
PENDULUM_TRUE_WEIGHTS = np.array([-1.0, -0.1, -0.001])   # thesis Eq. 8.2: R = -(theta^2 + 0.1 theta_dot^2 + 0.001 u^2)
PENDULUM_FEATURE_NAMES = ("theta^2", "theta_dot^2", "u^2")


def pendulum_angle(observations) -> np.ndarray:
    """theta = atan2(sin theta, cos theta) in [-pi, pi] (0 = upright) from Pendulum observations [cos, sin, theta_dot]."""
    obs = np.asarray(observations, dtype=float)
    return np.arctan2(obs[..., 1], obs[..., 0])


def pendulum_features(observations, actions) -> np.ndarray:
    """phi(s, a) = [theta^2, theta_dot^2, u^2] (thesis section 8.1.3) for a batch: observations (n, 3)
    [cos, sin, theta_dot], actions (n, 1) or (n,); shape (n, 3). The torque is clipped to [-2, 2] first, as the
    env does before computing its reward."""
    obs = np.asarray(observations, dtype=float)
    u = np.asarray(actions, dtype=float)
    if obs.ndim != 2 or obs.shape[1] != 3:
        raise ValueError(f"Pendulum observations must have shape (n, 3) = [cos, sin, theta_dot], got {obs.shape}")
    if u.shape not in ((obs.shape[0],), (obs.shape[0], 1)):
        raise ValueError(f"Pendulum actions must have shape ({obs.shape[0]},) or ({obs.shape[0]}, 1), got {u.shape}")
    u = np.clip(u.reshape(-1), -2.0, 2.0)
    return np.stack([pendulum_angle(obs) ** 2, obs[:, 2] ** 2, u ** 2], axis=1)


pendulum_features.n_features = 3


def pendulum_reward(w, theta, theta_dot, u=0.0) -> np.ndarray:
    """w . [theta^2, theta_dot^2, u^2] on a grid (broadcast), for the contour plots of thesis Fig. 8.7."""
    w = np.asarray(w, dtype=float)
    return w[0] * np.square(theta) + w[1] * np.square(theta_dot) + w[2] * np.square(u)


def pendulum_brake_policy(obs) -> np.ndarray:
    """A hand-made Pendulum policy: torque against the motion (u = -theta_dot, clipped), so it comes to rest hanging."""
    return np.clip([-float(np.asarray(obs)[2])], -2.0, 2.0).astype(np.float32)


def pendulum_spin_policy(obs) -> np.ndarray:
    """A hand-made Pendulum policy: full torque along the motion, so it pumps energy in and spins for ever."""
    return np.array([2.0 if float(np.asarray(obs)[2]) >= 0 else -2.0], dtype=np.float32)


def mountaincar_features(n: int = 50, *, sigma: float = 0.5):
    """N Gaussian bumps over the car's position [-1.2, 0.6] (thesis Eq. 8.1), on observations (n, 2) [position,
    velocity]; ``sigma`` is the bumps' standard deviation in position units (the thesis: 0.5, its Eq. 8.1 writes
    sigma^2 = 0.5 but its text says standard deviation). Centres -1.2 + 1.8 i / (N - 1), i = 0 .. N - 1."""
    rbf = gaussian_rbf(-1.2, 0.6, n, sigma=sigma / 1.8)

    def phi(observations):
        obs = np.asarray(observations, dtype=float)
        if obs.ndim != 2 or obs.shape[1] != 2:
            raise ValueError(f"MountainCar observations must have shape (n, 2) = [position, velocity], got {obs.shape}")
        return rbf(obs[:, :1])

    phi.n_features = rbf.n_features
    phi.centres = rbf.centres[:, 0]
    return phi


def energy_pumping_policy(obs) -> int:
    """MountainCar's hand-written expert: push the way the car moves (2 = right if velocity >= 0, else 0 = left),
    which pumps energy into the swing and reaches the flag from every start."""
    return 2 if float(np.asarray(obs)[1]) >= 0.0 else 0


# -- the solver in the loop -----------------------------------------------------------------------
def wrapped_env(env_id: str, features: Callable, w, *, uses_actions: bool) -> gym.Env:
    """``env_id`` with its reward replaced by w . phi of the state left (and of the action if ``uses_actions``)."""
    if uses_actions:
        step_features = lambda o, a, o2: features(np.asarray(o)[None], np.asarray(a)[None])[0]   # noqa: E731
    else:
        step_features = lambda o, a, o2: features(np.asarray(o)[None])[0]                        # noqa: E731
    return LinearRewardWrapper(gym.make(env_id), step_features, w)


def sac_solver(env_id: str, features: Callable, *, total_steps: int = 5_000, seed: int = 0, **sac_kwargs) -> Callable:
    """``solver(w)``: a SAC (v2) run of ``total_steps`` on ``env_id`` with reward w . phi(s, a); returns its
    deterministic policy. Small, fast networks by default (64x64, lr 3e-3, batch 64; on the true Pendulum reward
    seed 0 scores -154 after 4,000 steps, but short runs are seed-sensitive). Call k (from 0) uses seed ``seed + k``."""
    from irl_course.deep.sac import sac

    kwargs = dict(hidden=(64, 64), lr=3e-3, batch_size=64, eval_every=0, progress=False) | sac_kwargs
    calls = [0]

    def solver(w):
        calls[0] += 1
        env = wrapped_env(env_id, features, w, uses_actions=True)
        threads = torch.get_num_threads()
        torch.set_num_threads(1)   # networks this small train fastest on one thread (dqn() does this itself)
        try:
            return sac(env, total_steps=total_steps, seed=seed + calls[0] - 1, **kwargs).policy
        finally:
            torch.set_num_threads(threads)
    return solver


def dqn_solver(env_id: str, features: Callable, *, total_steps: int = 40_000, seed: int = 0, **dqn_kwargs) -> Callable:
    """``solver(w)``: a DQN run of ``total_steps`` on ``env_id`` with reward w . phi(s) (RL-Zoo hyper-parameters
    for MountainCar-v0 unless overridden); returns its greedy policy. Call k (from 0) uses seed ``seed + k``."""
    from irl_course.deep.dqn import HYPERPARAMETERS, dqn

    kwargs = dict(HYPERPARAMETERS.get(env_id, {})) | dict(progress=False) | dqn_kwargs
    calls = [0]

    def solver(w):
        calls[0] += 1
        env = wrapped_env(env_id, features, w, uses_actions=False)
        return dqn(env, total_steps=total_steps, seed=seed + calls[0] - 1, **kwargs).policy
    return solver


def rollout_evaluator(env_id: str, features: Callable, gamma: float, *, episodes: int = 10, seed: int = 0,
                      uses_actions: bool = False) -> Callable:
    """``evaluate(policy) -> mu``: ``episodes`` rollouts on the true env, Eq. 3.29 (state or state-action
    features). ``evaluate.true_returns`` collects the mean true return of every policy measured."""
    def evaluate(policy):
        runs = collect(env_id, policy, episodes=episodes, seed=seed + 1_000 * (len(evaluate.true_returns) + 1))
        evaluate.true_returns.append(float(runs.rewards.sum() / runs.n_episodes))
        return expert_feature_expectations(runs, features, gamma, uses_actions=uses_actions)

    evaluate.true_returns = []
    return evaluate


def expert_feature_expectations(trajectories: Trajectories, features: Callable, gamma: float, *,
                                uses_actions: bool) -> np.ndarray:
    """mu = 1/m sum_i sum_{t=0}^{T_i - 1} gamma^t phi(s_t[, a_t]) of ``trajectories``, for state features phi(s) or
    state-action features phi(s, a). The last state s_T, which no action leaves, does not count: the wrapped env
    pays w . phi for the state it leaves, so w . mu is exactly the return the solver in the loop maximises."""
    # G_0 = sum_t gamma^t R_{t+1} (Eq. 2.3-2.4) with R_{t+1} = w . phi(s_t[, a_t])  =>  G_0 = w . mu (Eq. 3.29)
    step_features = features if uses_actions else (lambda observations, actions: features(observations))
    return state_action_feature_expectations(trajectories, step_features, gamma)


# -- the experiment -------------------------------------------------------------------------------
@dataclass
class ContinuousIRLResult:
    """``w`` the recovered weights; ``policy`` the policy trained on them; ``true_returns`` its true
    (undiscounted) returns on unseen episodes; ``index`` which solve of the loop produced it.

    ``history``: ``"w"`` (n, k) the weights of every solve, in order (LP: the random w_0, the LP's w_1 .. w_{J-1},
    then w_J for the final solve; apprenticeship: w_0 .. w_J), ``"solve_seconds"`` (n,); and one row per policy measured in the loop:
    ``"mu"`` (J, k) its feature expectations, ``"true_return"`` (J,) its mean true return; ``"margin"`` (J,)
    per iteration (LP: min_j w . (mu_E - mu_j) after the LP step, Eq. 3.28; apprenticeship: t_i, Eq. 3.30)."""

    method: str
    w: np.ndarray
    policy: object
    mu_expert: np.ndarray
    true_returns: np.ndarray
    index: int
    history: dict = field(default_factory=dict)
    seconds: float = 0.0


def continuous_irl(env_id: str, features: Callable, expert: Trajectories, *, solver: Callable, method: str = "lp",
                   uses_actions: bool = False, iterations: int = 3, gamma: float = 0.99, episodes: int = 10,
                   eval_episodes: int = 20, seed: int = 0, progress: bool | None = None) -> ContinuousIRLResult:
    """Algorithm 4 (``method="lp"``, Ng and Russell's p(x) = min(x, 2x)) or Algorithm 5 (``"projection"`` /
    ``"max_margin"``) on ``env_id`` with ``solver`` in the loop, then the policy trained on the recovered reward
    measured on the true reward over ``eval_episodes`` episodes (reset seeds 50_000 + i, unseen in training).

    Which policy is "the" answer: for LP IRL the final solve for the last LP's w (Algorithm 4, line 9); for
    apprenticeship learning, whose answer is a mixture, the policy whose measured mu is nearest mu_E (Abbeel
    and Ng's by-hand choice made by the same distance the algorithm minimises; no true reward is used).
    """
    if method not in ("lp", "projection", "max_margin"):
        raise ValueError(f"method must be 'lp', 'projection' or 'max_margin', got {method!r}")
    start = time.perf_counter()
    mu_E = expert_feature_expectations(expert, features, gamma, uses_actions=uses_actions)
    evaluate = rollout_evaluator(env_id, features, gamma, episodes=episodes, seed=seed, uses_actions=uses_actions)
    solved_w, seconds = [], []

    def timed_solver(w):              # the caller's solver, with a record of what it was asked and what it cost
        t0 = time.perf_counter()
        policy = solver(w)
        solved_w.append(np.asarray(w, dtype=float).copy())
        seconds.append(time.perf_counter() - t0)
        return policy

    if method == "lp":
        res = lp_irl_sampled(None, None, mu_E, solver=timed_solver, evaluate=evaluate, iterations=iterations,
                             gamma=gamma, seed=seed, progress=progress)
        mus, margin, policy, index = res.history["mu"], res.history["gap"], res.policy, len(solved_w) - 1
    else:
        res = apprenticeship(None, None, mu_E, solver=timed_solver, evaluate=evaluate, method=method,
                             iterations=iterations, epsilon=1e-9, gamma=gamma, seed=seed, progress=progress)
        mus, margin = res.mus, res.history["t"]
        index = int(np.argmin(np.linalg.norm(mus - mu_E, axis=1)))
        policy = res.policies[index]
    true_returns = evaluate_policy(policy, env_id, eval_episodes, 50_000, return_episode_returns=True)
    history = {"w": np.array(solved_w), "solve_seconds": np.array(seconds), "mu": np.asarray(mus),
               "true_return": np.array(evaluate.true_returns), "margin": np.asarray(margin)}
    return ContinuousIRLResult(method, solved_w[index], policy, mu_E, np.asarray(true_returns), index, history,
                               time.perf_counter() - start)


def pendulum_irl(*, method: str = "projection", iterations: int = 3, sac_steps: int = 8_000, episodes: int = 10,
                 eval_episodes: int = 20, gamma: float = 0.99, seed: int = 0,
                 progress: bool | None = None) -> ContinuousIRLResult:
    """Thesis section 8.1.3: phi = [theta^2, theta_dot^2, u^2], the shipped SAC expert (25 episodes), SAC with
    ``sac_steps`` per solve in the loop. ``benchmarks/make_irl_continuous.py`` runs it for the shipped artefact;
    what that run reached is on the benchmarks page (book/generated/benchmarks.md)."""
    from irl_course.irl.experts import load_expert

    solver = sac_solver("Pendulum-v1", pendulum_features, total_steps=sac_steps, seed=seed)
    return continuous_irl("Pendulum-v1", pendulum_features, load_expert("pendulum"), solver=solver, method=method,
                          uses_actions=True, iterations=iterations, gamma=gamma, episodes=episodes,
                          eval_episodes=eval_episodes, seed=seed, progress=progress)


def mountaincar_irl(*, method: str = "lp", n_features: int = 50, sigma: float = 0.5, iterations: int = 3,
                    dqn_steps: int = 40_000, expert_episodes: int = 20, episodes: int = 10, eval_episodes: int = 20,
                    gamma: float = 0.99, seed: int = 0, progress: bool | None = None, **dqn_kwargs) -> ContinuousIRLResult:
    """Thesis section 8.1.2: N Gaussian bumps over the position (Eq. 8.1), the energy-pumping expert,
    DQN with ``dqn_steps`` per solve in the loop. ``benchmarks/make_irl_continuous.py`` runs it for the shipped
    artefact; what that run reached is on the benchmarks page (book/generated/benchmarks.md)."""
    features = mountaincar_features(n_features, sigma=sigma)
    expert = collect("MountainCar-v0", energy_pumping_policy, episodes=expert_episodes, seed=seed + 20_000)
    dqn_run = dqn_solver("MountainCar-v0", features, total_steps=dqn_steps, seed=seed, **dqn_kwargs)
    track = np.stack([np.linspace(-1.2, 0.6, 181), np.zeros(181)], axis=1)

    def solver(w):   # same policy for any positive multiple of w: scale to max |w . phi| = 1 like the true -1 per step
        top = float(np.abs(features(track) @ w).max())
        return dqn_run(w / top if top > 0 else w)
    return continuous_irl("MountainCar-v0", features, expert, solver=solver, method=method, iterations=iterations,
                          gamma=gamma, episodes=episodes, eval_episodes=eval_episodes, seed=seed, progress=progress)


def pendulum_angles(policy, *, episodes: int = 20, seed: int = 50_000) -> np.ndarray:
    """theta(t) (episodes, 201) of ``policy`` on Pendulum-v1 (reset seeds seed, seed + 1, ...), for thesis Fig. 8.8."""
    runs = collect("Pendulum-v1", policy, episodes=episodes, seed=seed)
    return pendulum_angle(runs.observations).reshape(episodes, -1)

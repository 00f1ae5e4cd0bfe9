"""Environments in, episodes out.

Every entry point in the course accepts an environment as a Gymnasium id (``"FrozenLake-v1"``), a
zero-argument factory (``lambda: gym.make("Taxi-v4", is_rainy=True)``) or an environment instance.
:func:`make_env` turns any of these into an ``Env``; :func:`rollout` plays one episode, and
:func:`evaluate_policy` scores a policy on seeded episodes (the course's one evaluation).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import gymnasium as gym
import numpy as np

# A greedy tabular policy can walk into a wall forever; never roll out without a cap.
DEFAULT_MAX_STEPS = 10_000


def make_env(env: str | Callable[[], gym.Env] | gym.Env, **kwargs: Any) -> gym.Env:
    """Return a Gymnasium environment from an id, a zero-argument factory or an instance.

    ``kwargs`` go to ``gym.make`` and are only allowed with an id.
    """
    if isinstance(env, str):
        return gym.make(env, **kwargs)
    if kwargs:
        raise TypeError(f"keyword arguments {sorted(kwargs)} can only be used with an environment id")
    if isinstance(env, gym.Env):
        return env
    if callable(env):
        made = env()
        if not isinstance(made, gym.Env):
            raise TypeError(f"the environment factory returned {type(made).__name__}, not a gymnasium.Env")
        return made
    raise TypeError(
        f"expected a Gymnasium id, a zero-argument factory or a gymnasium.Env, got {type(env).__name__}"
    )


@dataclass
class Episode:
    """One episode: ``observations`` has one more entry than ``actions`` and ``rewards``.

    ``terminated`` means the MDP reached a terminal state (no future reward); ``truncated`` means it
    was cut off (a time limit) and the last state still has a value. The difference matters for
    bootstrapping, from chapter 02 on.
    """

    observations: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    terminated: bool
    truncated: bool

    @property
    def length(self) -> int:
        return len(self.rewards)

    @property
    def total_reward(self) -> float:
        """The undiscounted return G = R_1 + ... + R_T (thesis Eq. 2.1-2.2)."""
        return float(np.sum(self.rewards))

    def discounted_return(self, gamma: float) -> float:
        """G = sum_t gamma^t R_{t+1} (thesis Eq. 2.3-2.4)."""
        return float(np.sum(self.rewards * gamma ** np.arange(self.length)))


def _as_policy(policy, env: gym.Env) -> Callable[[Any], Any]:
    if policy is None:
        return lambda obs: env.action_space.sample()
    if callable(policy):
        return policy
    table = np.asarray(policy)
    if table.ndim == 1 and np.issubdtype(table.dtype, np.integer):
        return lambda obs: int(table[obs])
    raise TypeError("policy must be None (random), a callable obs -> action, or an int array indexed by state")


def rollout(env, policy=None, *, seed: int | None = None, max_steps: int | None = None) -> Episode:
    """Play one episode of ``policy`` in ``env`` and return it as an :class:`Episode`.

    ``policy`` is ``None`` (uniform random actions from ``env.action_space``), a callable
    ``obs -> action``, or a deterministic tabular policy (an int array indexed by state). ``seed``
    seeds both the reset and the action space. The episode stops at ``terminated``, at ``truncated``
    or after ``max_steps`` steps (reported as truncated).
    """
    env = make_env(env)
    cap = DEFAULT_MAX_STEPS if max_steps is None else int(max_steps)
    if cap < 1:
        raise ValueError(f"max_steps must be at least 1, got {max_steps}")
    act = _as_policy(policy, env)
    if seed is not None:
        env.action_space.seed(seed)
    obs, _ = env.reset(seed=seed)
    observations, actions, rewards = [obs], [], []
    terminated = truncated = False
    while not (terminated or truncated):
        action = act(obs)
        obs, reward, terminated, truncated, _ = env.step(action)
        observations.append(obs)
        actions.append(action)
        rewards.append(reward)
        if len(rewards) >= cap and not terminated:
            truncated = True
    return Episode(np.asarray(observations), np.asarray(actions), np.asarray(rewards, dtype=float),
                   bool(terminated), bool(truncated))


# Seeds of the *training* evaluations, one rule for every trainer (dqn, vpg/trpo/ppo, ddpg/td3/sac, gail):
# evaluation episode i of a run with training seed s resets with s + EVAL_SEED + i, unless the run is given
# its own ``eval_seed`` (several runs evaluated on the same starts, as chapter 10's transfer study does).
# GAIL counts from seed + 50_000 instead, past the starts its shipped expert demonstrations were recorded on.
EVAL_SEED = 10_000


def training_eval_seed(seed: int, eval_seed: int | None = None, *, base: int = EVAL_SEED) -> int:
    """The reset seed of training-evaluation episode 0 (episode i adds i): ``eval_seed`` when given, else
    ``seed + base``."""
    return int(seed) + int(base) if eval_seed is None else int(eval_seed)


def play_lockstep(act, envs: list[gym.Env], *, seed: int) -> tuple[np.ndarray, list[dict]]:
    """One episode in each of ``envs`` (env i reset with ``seed + i``), all stepped together: ``act`` maps the
    (m, obs_dim) batch of the m episodes still running to their m actions, one forward pass per time step.
    Returns the undiscounted returns and each episode's final ``info``. The batched counterpart of
    :func:`evaluate_policy`, used by the trainers' periodic evaluations."""
    if not envs:
        return np.zeros(0), []
    obs = np.stack([np.asarray(e.reset(seed=seed + i)[0], dtype=np.float32) for i, e in enumerate(envs)])
    returns, running = np.zeros(len(envs)), np.ones(len(envs), dtype=bool)
    final_infos: list[dict] = [{} for _ in envs]
    while running.any():
        idx = np.flatnonzero(running)
        actions = act(obs[idx])
        for j, a in zip(idx, actions):
            o, r, terminated, truncated, final_infos[j] = envs[j].step(a)
            returns[j] += r
            obs[j] = o
            running[j] = not (terminated or truncated)
    return returns, final_infos


# Seeds that *judge* a trained policy: no training evaluation of the course reaches them (those reset from
# seed + 10_000, or seed + 50_000 in GAIL), so a policy picked as best by its training evaluations is never
# scored on the episodes that picked it.
HELDOUT_SEED = 1_000_000


def evaluate_policy(policy, env, n_episodes: int = 10, seed: int = HELDOUT_SEED, *, max_steps: int | None = None,
                    return_episode_returns: bool = False):
    """Play ``n_episodes`` episodes of ``policy`` on ``env``; return the ``(mean, std)`` of their undiscounted returns.

    The one evaluation of the course, for chapters, tests and benchmarks alike. Episode ``i`` resets the env
    and seeds its action space with ``seed + i``, so the same policy gets the same score wherever it is
    evaluated. The default ``seed``, ``HELDOUT_SEED``, starts where no trainer's training evaluations reach
    (they reset from ``seed + 10_000``, or ``seed + 50_000`` in GAIL): a ``best_policy`` chosen by those is
    not scored on the episodes that chose it.

    ``policy`` is a callable ``obs -> action`` (pass the deterministic one: every trainer's ``result.policy``
    and ``result.best_policy`` are), ``None`` for uniform random actions, or a tabular policy (an int array
    indexed by state). ``env`` is a Gymnasium id, a zero-argument factory or an env instance.
    ``max_steps`` caps each episode (default 10_000). ``return_episode_returns=True`` returns the
    ``(n_episodes,)`` array of returns instead of their mean and standard deviation.
    """
    if isinstance(n_episodes, bool) or not isinstance(n_episodes, (int, np.integer)) or n_episodes < 1:
        raise ValueError(f"n_episodes must be a positive integer, got {n_episodes!r}")
    env = make_env(env)
    returns = np.array([rollout(env, policy, seed=int(seed) + i, max_steps=max_steps).total_reward
                        for i in range(int(n_episodes))])
    if return_episode_returns:
        return returns
    return float(returns.mean()), float(returns.std())

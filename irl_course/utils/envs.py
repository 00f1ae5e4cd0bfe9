"""Environments in, episodes out.

Every entry point in the course accepts an environment as a Gymnasium id (``"FrozenLake-v1"``), a
zero-argument factory (``lambda: gym.make("Taxi-v4", is_rainy=True)``) or an environment instance.
:func:`make_env` turns any of these into an ``Env``; :func:`rollout` plays one episode.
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


def evaluate(env, policy, *, episodes: int = 10, seed: int = 0, max_steps: int | None = None) -> np.ndarray:
    """Undiscounted returns of ``episodes`` episodes of ``policy``, seeded ``seed, seed + 1, ...``.

    Used for the "greedy evaluation" of every learning chapter: pass the deterministic policy.
    """
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    env = make_env(env)
    return np.array([rollout(env, policy, seed=seed + i, max_steps=max_steps).total_reward for i in range(episodes)])
# Seeds that *judge* a trained policy: no training evaluation of the course reaches them (those reset with
# 10_000 + i, seed + 10_000 + i or, in GAIL, seed + 50_000 + i), so a policy picked as best by its training evaluations is never scored on the episodes that picked it.
HELDOUT_SEED = 1_000_000


def evaluate_heldout(env, policy: Callable | None, *, episodes: int = 20, max_steps: int | None = None) -> np.ndarray:
    """Returns of ``episodes`` deterministic episodes of ``policy`` (obs -> action; ``None``: random actions),
    episode i reset with seed ``HELDOUT_SEED + i``. The one rule for judging ``result.policy`` and
    ``result.best_policy`` of every trainer. ``env`` is a Gymnasium id, a factory or an env instance."""
    return evaluate(make_env(env), policy, episodes=episodes, seed=HELDOUT_SEED, max_steps=max_steps)



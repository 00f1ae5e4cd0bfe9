"""Wrappers for imitation learning (chapter 07).

:class:`FixedHorizon` makes every episode exactly ``horizon`` steps long. Why: GAIL's usual reward
-log(1 - D) is positive at every step, so in an env whose episodes end early on failure (CartPole),
any positive reward teaches "stay alive" (the survival bonus; Kostrikov et al. 2019, "Discriminator-
Actor-Critic"), and GAIL looks like it imitates even with a discriminator that learned nothing. With a
fixed horizon, episode length carries no information, and only the learned reward can make a difference.

When the wrapped env reports ``terminated``, the wrapper does **not** reset it: it freezes it in an
absorbing state. Every later step returns the terminal observation again, reward 0 (the true reward:
nothing more is earned) and ``terminated=False``, until ``horizon`` steps have passed, when the episode is
truncated. The discriminator sees the frozen terminal states, which no expert visits, and learns to
score them low: falling over becomes costly through the learned reward, not through the episode ending.
``info["absorbing"]`` tells whether the step was in the absorbing state.

:class:`DiscreteActions` and :func:`discretize_actions` turn a continuous task and its demonstrations into
a discrete one, for the discretised GAIL of thesis §8.3.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from irl_course.irl.demonstrations import Trajectories


class FixedHorizon(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Episodes of exactly ``horizon`` steps; a terminated env is frozen in its terminal state (see module doc)."""

    def __init__(self, env: gym.Env, horizon: int):
        if isinstance(horizon, bool) or not isinstance(horizon, (int, np.integer)) or horizon < 1:
            raise ValueError(f"horizon must be a positive integer, got {horizon!r}")
        gym.utils.RecordConstructorArgs.__init__(self, horizon=horizon)
        gym.Wrapper.__init__(self, env)
        self.horizon = int(horizon)
        self._t = 0
        self._frozen_obs = None

    def reset(self, **kwargs):
        self._t, self._frozen_obs = 0, None
        return self.env.reset(**kwargs)

    def step(self, action):
        self._t += 1
        truncated = self._t >= self.horizon
        if self._frozen_obs is not None:  # absorbing state: no dynamics, no reward
            return self._frozen_obs.copy(), 0.0, False, truncated, {"absorbing": True}
        obs, reward, terminated, _inner_truncated, info = self.env.step(action)
        if terminated:
            self._frozen_obs = np.array(obs, copy=True)
        # the inner env's own time limit is ignored: only our horizon ends an episode
        return obs, float(reward), False, truncated, {**info, "absorbing": False}


def fixed_horizon(env_id: str, horizon: int):
    """A zero-argument factory for ``FixedHorizon(gym.make(env_id, max_episode_steps=horizon), horizon)``."""
    return lambda: FixedHorizon(gym.make(env_id, max_episode_steps=horizon), horizon)


class DiscreteActions(gym.ActionWrapper, gym.utils.RecordConstructorArgs):
    """A 1-D Box action space cut into ``bins`` evenly spaced levels: action ``i`` plays ``levels[i]``.

    The discretised GAIL of thesis §8.3 in miniature: a discrete PPO imitates an expert whose continuous
    actions were rounded to the nearest level by :func:`discretize_actions` (rounding error included).
    """

    def __init__(self, env: gym.Env, bins: int):
        space = env.action_space
        if not (isinstance(space, gym.spaces.Box) and space.shape == (1,)):
            raise TypeError(f"DiscreteActions needs a Box action space of shape (1,), got {space}")
        if isinstance(bins, bool) or not isinstance(bins, (int, np.integer)) or bins < 2:
            raise ValueError(f"bins must be an integer >= 2, got {bins!r}")
        gym.utils.RecordConstructorArgs.__init__(self, bins=bins)
        gym.ActionWrapper.__init__(self, env)
        self.levels = np.linspace(space.low[0], space.high[0], int(bins)).astype(space.dtype)
        self.action_space = gym.spaces.Discrete(int(bins))

    def action(self, action):
        return self.levels[int(action)].reshape(1)


def discretize_actions(expert: Trajectories, levels: np.ndarray) -> Trajectories:
    """``expert`` with every continuous action replaced by the index of the nearest of ``levels``."""
    levels = np.asarray(levels, dtype=np.float64).reshape(-1)
    actions = np.asarray(expert.actions, dtype=np.float64)
    if actions.ndim != 2 or actions.shape[1] != 1:
        raise ValueError(f"discretize_actions needs 1-D continuous actions of shape (N, 1), got {actions.shape}")
    index = np.abs(actions - levels[None, :]).argmin(axis=1).astype(np.int64)
    return Trajectories(expert.observations, index, expert.lengths, expert.rewards, expert.terminated)


def discrete_actions(env_id: str, bins: int):
    """A zero-argument factory for ``DiscreteActions(gym.make(env_id), bins)``."""
    return lambda: DiscreteActions(gym.make(env_id), bins)

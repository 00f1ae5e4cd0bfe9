"""Wrappers for imitation learning (chapter 07).

:class:`FixedHorizon` makes every episode exactly ``horizon`` steps long. Why: GAIL's usual reward
-log(1 - D) is positive at every step, so in an env whose episodes end early on failure (CartPole),
*any* positive reward teaches "stay alive" (the survival bonus; Kostrikov et al. 2019, "Discriminator-
Actor-Critic"), and GAIL looks like it imitates even with a discriminator that learned nothing. With a
fixed horizon, episode length carries no information, and only the learned reward can make a difference.

When the wrapped env reports ``terminated``, the wrapper does **not** reset it: it *freezes* it in an
absorbing state. Every later step returns the terminal observation again, reward 0 (the true reward:
nothing more is earned) and ``terminated=False``, until ``horizon`` steps have passed, when the episode is
truncated. The discriminator sees the frozen terminal states, which no expert visits, and learns to
score them low: falling over becomes costly through the learned reward, not through the episode ending.
``info["absorbing"]`` tells whether the step was in the absorbing state.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np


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

"""Train any agent on a learned reward: a Gymnasium wrapper that swaps the env's reward for w . phi.

The IRL loops of chapter 06 solve "the MDP with reward w . phi" again and again. On a known model that
is value iteration (:func:`irl_course.irl.lp_irl.value_iteration_solver`); with only a simulator it is
any RL algorithm trained on the wrapped env, which is what this wrapper is for:

    env = LinearRewardWrapper(gym.make("CliffWalking-v1"), lambda s, a, s2: phi(s2), w)

``features(obs, action, next_obs)`` returns a vector (k,); the step's reward becomes its dot product
with ``w``. The original reward is kept in ``info["original_reward"]`` so learning curves can still be
measured on the true task. Everything else (spaces, termination, truncation) passes through.
"""

from __future__ import annotations

from typing import Callable

import gymnasium as gym
import numpy as np


class LinearRewardWrapper(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Replace the reward by ``features(obs, action, next_obs) @ w``; see the module docstring."""

    def __init__(self, env: gym.Env, features: Callable, w):
        gym.utils.RecordConstructorArgs.__init__(self, features=features, w=w)
        gym.Wrapper.__init__(self, env)
        w = np.asarray(w, dtype=float)
        if w.ndim != 1 or w.size == 0 or not np.all(np.isfinite(w)):
            raise ValueError(f"w must be a finite 1-D array of weights, got shape {w.shape}")
        if not callable(features):
            raise TypeError(f"features must be a callable (obs, action, next_obs) -> (k,), "
                            f"got {type(features).__name__}")
        self.features, self.w = features, w
        self._obs = None

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._obs = obs
        return obs, info

    def step(self, action):
        if self._obs is None:
            raise RuntimeError("call reset() before step()")
        next_obs, reward, terminated, truncated, info = self.env.step(action)
        phi = np.asarray(self.features(self._obs, action, next_obs), dtype=float)
        if phi.shape != self.w.shape:
            raise ValueError(f"features(obs, action, next_obs) returned shape {phi.shape}; the weights need "
                             f"{self.w.shape}")
        if not np.all(np.isfinite(phi)):
            raise ValueError("features(obs, action, next_obs) returned NaN or infinite values")
        self._obs = next_obs
        info = {**info, "original_reward": reward}
        return next_obs, float(phi @ self.w), terminated, truncated, info

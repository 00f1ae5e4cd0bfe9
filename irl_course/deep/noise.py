"""Exploration noise for deterministic actors (DDPG, TD3): Gaussian and Ornstein-Uhlenbeck.

A deterministic policy ``mu(s)`` never explores on its own, so DDPG adds noise to the action it
executes (thesis Algorithm 3, line 5: ``a_t = mu(s_t) + N``). Two kinds are common:

* **Gaussian**: independent ``N(0, sigma^2)`` every step.
* **Ornstein-Uhlenbeck** (Uhlenbeck and Ornstein 1930), the choice of Lillicrap et al. (2015) and of
  the thesis's Pendulum agent (thesis §8.1.3): a mean-reverting random walk,

      x_{t+1} = x_t + theta (mu - x_t) dt + sigma sqrt(dt) eps_t,   eps_t ~ N(0, I),

  whose consecutive values are correlated, so the pushes last several steps (useful for momentum-
  driven tasks). Its stationary standard deviation is ``sigma / sqrt(2 theta)`` (for small dt).

Both are in the actor's normalised units ([-1, 1] per action dimension); the algorithms scale them
by the half-width of the action box. Each owns a seeded ``numpy.random.Generator``; call ``reset()``
at the start of every episode (it matters only for OU, whose state carries over).
"""

from __future__ import annotations

import numpy as np


class GaussianNoise:
    """Independent ``N(mean, sigma^2)`` noise of shape ``shape``."""

    def __init__(self, shape: tuple[int, ...], *, sigma: float = 0.1, mean: float = 0.0, seed: int = 0):
        if sigma < 0:
            raise ValueError(f"sigma must be non-negative, got {sigma}")
        self.shape, self.sigma, self.mean = tuple(shape), float(sigma), float(mean)
        self.rng = np.random.default_rng(seed)

    def reset(self) -> None:
        """Gaussian noise has no state; kept so both kinds are used the same way."""

    def __call__(self) -> np.ndarray:
        return (self.mean + self.sigma * self.rng.standard_normal(self.shape)).astype(np.float32)

    def __repr__(self) -> str:
        return f"GaussianNoise(sigma={self.sigma})"


class OrnsteinUhlenbeckNoise:
    """Ornstein-Uhlenbeck process ``x += theta (mu - x) dt + sigma sqrt(dt) N(0, I)``.

    Defaults are Lillicrap et al.'s theta = 0.15 and sigma = 0.2, with dt = 1 (one environment step).
    """

    def __init__(self, shape: tuple[int, ...], *, sigma: float = 0.2, theta: float = 0.15, dt: float = 1.0,
                 mean: float = 0.0, seed: int = 0):
        if sigma < 0 or theta < 0 or dt <= 0:
            raise ValueError(f"need sigma >= 0, theta >= 0, dt > 0; got sigma={sigma}, theta={theta}, dt={dt}")
        self.shape = tuple(shape)
        self.sigma, self.theta, self.dt, self.mean = float(sigma), float(theta), float(dt), float(mean)
        self.rng = np.random.default_rng(seed)
        self.x = np.full(self.shape, self.mean)

    def reset(self) -> None:
        """Start a new episode at the mean."""
        self.x = np.full(self.shape, self.mean)

    def __call__(self) -> np.ndarray:
        self.x = (self.x + self.theta * (self.mean - self.x) * self.dt
                  + self.sigma * np.sqrt(self.dt) * self.rng.standard_normal(self.shape))
        return self.x.astype(np.float32)

    def __repr__(self) -> str:
        return f"OrnsteinUhlenbeckNoise(sigma={self.sigma}, theta={self.theta}, dt={self.dt})"


def make_noise(kind: str, shape: tuple[int, ...], *, sigma: float, seed: int):
    """``"gaussian"``, ``"ou"`` or ``"none"`` (zero noise) by name."""
    if kind == "gaussian":
        return GaussianNoise(shape, sigma=sigma, seed=seed)
    if kind == "ou":
        return OrnsteinUhlenbeckNoise(shape, sigma=sigma, seed=seed)
    if kind == "none":
        return GaussianNoise(shape, sigma=0.0, seed=seed)
    raise ValueError(f"unknown noise {kind!r}; choose 'gaussian', 'ou' or 'none'")

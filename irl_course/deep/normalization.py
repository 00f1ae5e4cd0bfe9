"""Running normalisation of observations and rewards for the policy-gradient chapter (04).

Policy-gradient methods are sensitive to the scale of their inputs: Pendulum-v1's angular velocity
lives in [-8, 8] while cos/sin live in [-1, 1], and its rewards reach -16 per step. Two small tools fix
the scales without knowing them in advance:

* :class:`ObsNormalizer` keeps a running mean and variance of every observation it has seen and maps
  ``obs -> clip((obs - mean) / sqrt(var + eps), -clip, clip)``;
* :class:`RewardScaler` divides rewards by a running standard deviation of the discounted return
  (not of the reward itself; this is what SB3's ``VecNormalize`` and CleanRL's ``NormalizeReward`` do),
  so that value targets stay of order one whatever gamma is.

Both are updated from training rollouts only, and only with real transitions: a Gymnasium vector env in
NEXT_STEP autoreset mode spends the step after an episode's end on resetting that copy (the action is
ignored, the reward is 0, the observation it acted on is the last one of the old episode), so those rows
are passed as ``valid=False`` and left out of the statistics. The learned ``policy`` keeps the
normaliser and uses its frozen statistics, so evaluation does not move them.
"""

from __future__ import annotations

import numpy as np


class RunningMeanStd:
    """Mean and variance of a stream of batches (the parallel form of Welford's algorithm, Chan et al. 1979)."""

    def __init__(self, shape: tuple[int, ...] = ()):
        self.mean = np.zeros(shape, dtype=np.float64)
        self.var = np.ones(shape, dtype=np.float64)
        self.count = 1e-4  # a tiny prior count keeps the first update finite

    def update(self, batch: np.ndarray) -> None:
        batch = np.asarray(batch, dtype=np.float64).reshape(-1, *self.mean.shape)
        if batch.shape[0] == 0:   # e.g. every copy of a vector env was resetting: nothing to learn from
            return
        b_mean, b_var, b_count = batch.mean(axis=0), batch.var(axis=0), batch.shape[0]
        delta = b_mean - self.mean
        total = self.count + b_count
        self.mean = self.mean + delta * b_count / total
        m2 = self.var * self.count + b_var * b_count + delta**2 * self.count * b_count / total
        self.var = m2 / total
        self.count = total


class ObsNormalizer:
    """``(obs - running mean) / running std``, clipped to ``[-clip, clip]``; ``update`` only when training."""

    def __init__(self, shape: tuple[int, ...], *, clip: float = 10.0, eps: float = 1e-8):
        self.stats = RunningMeanStd(shape)
        self.clip, self.eps = float(clip), float(eps)

    def update(self, obs: np.ndarray, valid: np.ndarray | None = None) -> None:
        """Add a batch of observations (n, *shape) to the running statistics; rows with ``valid`` False
        (vector-env autoreset rows) are left out."""
        obs = np.asarray(obs)
        self.stats.update(obs if valid is None else obs[np.asarray(valid, dtype=bool)])

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        z = (np.asarray(obs, dtype=np.float64) - self.stats.mean) / np.sqrt(self.stats.var + self.eps)
        return np.clip(z, -self.clip, self.clip).astype(np.float32)

    def state_dict(self) -> dict:
        return {"mean": self.stats.mean.copy(), "var": self.stats.var.copy(), "count": self.stats.count}


class RewardScaler:
    """Scale rewards by the running std of the discounted return ``G <- gamma G + r`` (reset at episode ends)."""

    def __init__(self, n_envs: int, gamma: float, *, clip: float = 10.0, eps: float = 1e-8):
        self.stats = RunningMeanStd(())
        self.returns = np.zeros(n_envs)
        self.gamma, self.clip, self.eps = float(gamma), float(clip), float(eps)

    def __call__(self, rewards: np.ndarray, dones: np.ndarray, valid: np.ndarray | None = None) -> np.ndarray:
        """Scaled rewards of one vector step (n_envs,). Rows with ``valid`` False (autoreset rows) neither
        extend the running return nor enter its statistics, and their scaled reward is 0."""
        rewards = np.asarray(rewards, dtype=np.float64)
        valid = np.ones(rewards.shape, dtype=bool) if valid is None else np.asarray(valid, dtype=bool)
        self.returns = np.where(valid, self.returns * self.gamma + rewards, self.returns)   # G <- gamma G + r
        self.stats.update(self.returns[valid])
        self.returns[np.asarray(dones, dtype=bool) & valid] = 0.0
        scaled = np.clip(rewards / np.sqrt(self.stats.var + self.eps), -self.clip, self.clip)
        return np.where(valid, scaled, 0.0)

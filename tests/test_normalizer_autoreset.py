"""The observation normaliser and the reward scaler learn from real transitions only (issue 15).

Gymnasium 1.x vector envs autoreset in NEXT_STEP mode: the step after an episode ends resets that copy,
ignores the action and returns reward 0. The row of that step holds the old episode's last observation,
which the policy never acts on. Here that observation is a distinctive 1000, and each env's rewards are
1, 2, ..., L in an episode of length L, so any autoreset row that leaks into the statistics shows.
"""

import gymnasium as gym
import numpy as np
import pytest
import torch

from irl_course.deep.distributions import make_critic, make_policy
from irl_course.deep.normalization import ObsNormalizer, RewardScaler, RunningMeanStd
from irl_course.deep.pg_common import Collector

TERMINAL_OBS = 1000.0
GAMMA = 0.9


class Countdown(gym.Env):
    """Observation = the step within the episode (0 after reset); reward of step k = k; the episode ends
    after ``length`` steps, on the distinctive observation TERMINAL_OBS."""

    observation_space = gym.spaces.Box(-np.inf, np.inf, (1,), np.float32)
    action_space = gym.spaces.Discrete(2)

    def __init__(self, length: int):
        self.length = length

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.k = 0
        return np.zeros(1, np.float32), {}

    def step(self, action):
        self.k += 1
        done = self.k >= self.length
        obs = np.full(1, TERMINAL_OBS if done else self.k, np.float32)
        return obs, float(self.k), done, False, {}


def collect(n_steps: int = 13):
    envs = gym.vector.SyncVectorEnv([lambda: Countdown(3), lambda: Countdown(4)],
                                    autoreset_mode=gym.vector.AutoresetMode.NEXT_STEP)
    torch.manual_seed(0)
    actor = make_policy(envs.single_observation_space, envs.single_action_space, (8,))
    critic = make_critic(1, (8,))
    collector = Collector(envs, n_steps, seed=0, device=torch.device("cpu"), normalize_obs=True,
                          normalize_reward=True, gamma=GAMMA)
    return collector, collector.collect(actor, critic)


def reference(batch) -> RunningMeanStd:
    """The statistics of ``batch`` seen at once (Chan's merge is exact, so batching does not matter)."""
    stats = RunningMeanStd(np.shape(batch)[1:])
    stats.update(batch)
    return stats


def test_the_observation_statistics_are_those_of_the_real_rows():
    collector, buf = collect()
    assert (~buf.valid).sum() >= 4                                   # both copies autoreset, more than once
    assert np.all(collector.raw_rows[~buf.valid] == TERMINAL_OBS)    # those rows hold the old episode's s_T
    real = collector.raw_rows[buf.valid]
    stats = collector.obs_normalizer.stats
    assert stats.count == pytest.approx(real.shape[0] + 1e-4)
    np.testing.assert_allclose(stats.mean, reference(real).mean, rtol=1e-12)
    np.testing.assert_allclose(stats.var, reference(real).var, rtol=1e-12)
    np.testing.assert_allclose(stats.mean, real.mean(0), rtol=1e-4)  # the plain mean (prior count 1e-4 aside)
    assert stats.mean[0] < 3                                         # a leaked 1000 would make it > 100


def test_the_reward_statistics_are_those_of_the_real_returns():
    collector, buf = collect()
    # G <- gamma G + k over each env's real steps, reset after the last step of an episode
    returns, G, k = [], np.zeros(2), np.zeros(2)
    for t in range(buf.n_steps):
        for i in range(2):
            if buf.valid[t, i]:
                k[i] += 1
                G[i] = GAMMA * G[i] + k[i]
                returns.append(G[i])
                if buf.terminated[t, i]:
                    G[i] = k[i] = 0.0
    stats = collector.reward_scaler.stats
    assert len(returns) == buf.valid.sum() and stats.count == pytest.approx(len(returns) + 1e-4)
    np.testing.assert_allclose([stats.mean, stats.var], [reference(returns).mean, reference(returns).var],
                               rtol=1e-12)
    assert np.all(buf.rewards[~buf.valid] == 0.0)


def test_valid_masks_and_all_invalid_batches():
    norm = ObsNormalizer((2,))
    norm.update(np.array([[1.0, 2.0], [TERMINAL_OBS, TERMINAL_OBS], [3.0, 4.0]]), np.array([True, False, True]))
    np.testing.assert_allclose(norm.stats.mean, [2.0, 3.0], rtol=1e-4)
    before = norm.state_dict()
    norm.update(np.array([[TERMINAL_OBS, TERMINAL_OBS]]), np.array([False]))   # n_envs=1 on its reset step
    assert np.array_equal(norm.state_dict()["mean"], before["mean"]) and norm.state_dict()["count"] == before["count"]

    scaler = RewardScaler(2, GAMMA)
    out = scaler(np.array([1.0, 50.0]), np.array([False, False]), np.array([True, False]))
    assert out[1] == 0.0 and scaler.returns.tolist() == [1.0, 0.0] and scaler.stats.count == pytest.approx(1 + 1e-4)
    scaler(np.zeros(2), np.array([False, False]), np.array([False, False]))    # every copy resetting
    assert np.isfinite(scaler.stats.var) and scaler.stats.count == pytest.approx(1 + 1e-4)

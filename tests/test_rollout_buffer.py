"""Reward-to-go, GAE and the rollout buffer, including Gymnasium's NEXT_STEP autoreset."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces
from torch import nn

from irl_course.deep.distributions import make_policy
from irl_course.deep.pg_common import Collector, make_vector_env
from irl_course.deep.rollout_buffer import RolloutBuffer, gae, reward_to_go


def random_segment(rng, T=40, N=3):
    rewards = rng.normal(size=(T, N))
    values = rng.normal(size=(T, N))
    next_values = rng.normal(size=(T, N))
    terminated = rng.random((T, N)) < 0.1
    truncated = (rng.random((T, N)) < 0.1) & ~terminated
    return rewards, values, next_values, terminated, truncated


def gae_loop(rewards, values, next_values, terminated, truncated, gamma, lam):
    """Slow reference: for each (t, i), sum (gamma lam)^l delta_{t+l} until the episode ends."""
    T, N = rewards.shape
    out = np.zeros((T, N))
    for i in range(N):
        for t in range(T):
            total, k = 0.0, t
            while k < T:
                bootstrap = 0.0 if terminated[k, i] else next_values[k, i]
                delta = rewards[k, i] + gamma * bootstrap - values[k, i]
                total += (gamma * lam) ** (k - t) * delta
                if terminated[k, i] or truncated[k, i]:
                    break
                k += 1
            out[t, i] = total
    return out


def rtg_loop(rewards, next_values, terminated, truncated, gamma):
    T, N = rewards.shape
    out = np.zeros((T, N))
    for i in range(N):
        for t in range(T):
            total, k = 0.0, t
            while True:
                total += gamma ** (k - t) * rewards[k, i]
                if terminated[k, i]:
                    break
                if truncated[k, i] or k == T - 1:  # unseen future: bootstrap with V(s_{k+1})
                    total += gamma ** (k - t + 1) * next_values[k, i]
                    break
                k += 1
            out[t, i] = total
    return out


@pytest.mark.parametrize("gamma, lam", [(0.99, 0.95), (0.9, 0.0), (1.0, 1.0), (0.97, 0.5)])
def test_gae_equals_loop_reference(gamma, lam):
    segment = random_segment(np.random.default_rng(0))
    np.testing.assert_allclose(gae(*segment, gamma, lam), gae_loop(*segment, gamma, lam), atol=1e-10)


def test_reward_to_go_equals_loop_reference_and_gae_at_lambda_one():
    rewards, values, next_values, terminated, truncated = random_segment(np.random.default_rng(1))
    # Within an episode the next state's value is the next row's value (only then does GAE telescope).
    inside = ~(terminated | truncated)[:-1]
    next_values[:-1][inside] = values[1:][inside]
    rtg = reward_to_go(rewards, next_values, terminated, truncated, 0.95)
    np.testing.assert_allclose(rtg, rtg_loop(rewards, next_values, terminated, truncated, 0.95), atol=1e-10)
    # GAE(lambda = 1) is the reward-to-go minus the baseline.
    adv = gae(rewards, values, next_values, terminated, truncated, 0.95, 1.0)
    np.testing.assert_allclose(adv, rtg - values, atol=1e-10)


def test_truncation_bootstraps_and_termination_does_not():
    r, v = np.ones(3), np.zeros(3)
    nv = np.array([0.0, 0.0, 10.0])
    done = np.array([False, False, True])
    none = np.zeros(3, bool)
    assert reward_to_go(r, nv, done, none, 1.0).tolist() == [3.0, 2.0, 1.0]      # terminated: no future
    assert reward_to_go(r, nv, none, done, 1.0).tolist() == [13.0, 12.0, 11.0]   # truncated: + V(s_T)
    assert gae(r, v, nv, none, done, 1.0, 1.0).tolist() == [13.0, 12.0, 11.0]


# -- Gymnasium's NEXT_STEP autoreset, as the collector sees it -----------------------------------
class CountingEnv(gym.Env):
    """obs = [t], reward 1 per step; terminates at ``term_at`` (None: never; use a TimeLimit)."""

    observation_space = spaces.Box(-np.inf, np.inf, (1,), np.float32)
    action_space = spaces.Discrete(2)

    def __init__(self, term_at=None):
        self.term_at, self.t = term_at, 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.array([0.0], np.float32), {}

    def step(self, action):
        self.t += 1
        return np.array([self.t], np.float32), 1.0, self.t == self.term_at, False, {}


class TenTimesObs(nn.Module):
    """A 'critic' with V(s) = 10 t, so bootstrapped values are recognisable."""

    def forward(self, obs):
        return 10.0 * obs[:, :1]


def collect(factory, n_steps=8):
    envs = make_vector_env(factory, 2)
    actor = make_policy(envs.single_observation_space, envs.single_action_space)
    collector = Collector(envs, n_steps, seed=0, device=torch.device("cpu"))
    buf = collector.collect(actor, TenTimesObs())
    return collector, buf


def test_next_step_autoreset_rows_are_masked_and_truncation_bootstraps_from_the_final_obs():
    collector, buf = collect(lambda: gym.wrappers.TimeLimit(CountingEnv(), max_episode_steps=3))
    # Rows: obs 0, 1, 2 (step returns 3, truncated), then the reset row acting on the final obs 3.
    assert buf.obs[:, 0, 0].tolist() == [0, 1, 2, 3, 0, 1, 2, 3]
    assert buf.truncated[:, 0].tolist() == [False, False, True, False] * 2
    assert buf.valid[:, 0].tolist() == [True, True, True, False] * 2
    assert buf.rewards[:, 0].tolist() == [1, 1, 1, 0] * 2            # the reset step pays nothing
    buf.finish(collector.last_values, gamma=1.0, lam=1.0)
    # Truncated at s_3: the return from t = 0 is 1 + 1 + 1 + V(s_3) = 3 + 30.
    assert buf.returns[:3, 0].tolist() == [33.0, 32.0, 31.0]
    assert buf.tensors()["obs"].shape == (12, 1)                     # 2 of 8 rows per env dropped
    assert collector.ep_returns == [3.0, 3.0, 3.0, 3.0]


def test_termination_does_not_bootstrap_through_the_autoreset_row():
    collector, buf = collect(lambda: CountingEnv(term_at=3))
    buf.finish(collector.last_values, gamma=1.0, lam=1.0)
    assert buf.terminated[:, 0].tolist() == [False, False, True, False] * 2
    assert buf.returns[:3, 0].tolist() == [3.0, 2.0, 1.0]
    # The last row is mid-episode (obs 3 is the reset row's final obs; row 7 is invalid): row 4-6 is
    # the second episode, terminated at row 6, so its returns do not see last_values either.
    assert buf.returns[4:7, 0].tolist() == [3.0, 2.0, 1.0]


def test_rollout_ending_mid_episode_bootstraps_from_last_values():
    collector, buf = collect(lambda: CountingEnv(), n_steps=4)  # never ends
    buf.finish(collector.last_values, gamma=1.0, lam=1.0)
    assert collector.last_values.tolist() == [40.0, 40.0]
    assert buf.returns[:, 0].tolist() == [44.0, 43.0, 42.0, 41.0]


def test_gymnasium_next_step_autoreset_ignores_the_action_and_pays_zero():
    """The behaviour the buffer relies on (Gymnasium >= 1.0, SyncVectorEnv default)."""
    envs = gym.make_vec("CartPole-v1", num_envs=1, vectorization_mode="sync")
    assert envs.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    obs, _ = envs.reset(seed=0)
    done = False
    while not done:
        obs, reward, terminated, truncated, _ = envs.step(np.array([0]))
        done = bool(terminated[0] or truncated[0])
    final_obs = obs
    assert abs(final_obs[0, 2]) > 0.2 or abs(final_obs[0, 0]) > 2.4  # the real last state (pole fallen)
    reset_obs, reward, terminated, truncated, _ = envs.step(np.array([1]))
    assert reward[0] == 0.0 and not terminated[0] and not truncated[0]
    assert np.all(np.abs(reset_obs) <= 0.05)                         # CartPole's reset state
    envs.close()


def test_vector_env_in_same_step_mode_is_refused():
    envs = gym.make_vec("CartPole-v1", num_envs=1, vectorization_mode="sync",
                        vector_kwargs={"autoreset_mode": gym.vector.AutoresetMode.SAME_STEP})
    with pytest.raises(ValueError, match="NEXT_STEP"):
        make_vector_env(envs, 1)


def test_buffer_refuses_overfilling_and_early_finish():
    buf = RolloutBuffer(2, 1, 1, ())
    with pytest.raises(RuntimeError, match="after 0 of 2"):
        buf.finish(np.zeros(1), gamma=0.9, lam=0.9)
    for _ in range(2):
        buf.add(np.zeros((1, 1)), np.zeros(1), 0, 0, 0, False, False, True)
    with pytest.raises(RuntimeError, match="full"):
        buf.add(np.zeros((1, 1)), np.zeros(1), 0, 0, 0, False, False, True)

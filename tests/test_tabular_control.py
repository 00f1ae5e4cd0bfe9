"""Chapter 02's sample-based methods: learning thresholds at small, fixed-seed budgets, determinism,
bookkeeping details and input validation."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from portable import assert_k_of_n, seeds

from irl_course import rollout
from irl_course.tabular import (
    FiniteMDP,
    bellman_backup,
    epsilon_greedy,
    epsilon_greedy_probs,
    expected_sarsa,
    linear_decay,
    mc_prediction,
    monte_carlo_control,
    policy_evaluation,
    q_learning,
    sarsa,
    value_iteration,
)
from irl_course.tabular.monte_carlo import accumulate, visit_mask

CONTROL = [sarsa, expected_sarsa, q_learning]


def cliff_run(fn, seed):
    return fn("CliffWalking-v1", episodes=500, alpha=0.5, gamma=1.0, epsilon=0.1, seed=seed)


@pytest.mark.learning
@pytest.mark.numpy_only
def test_cliffwalking_q_learning_is_optimal_and_sarsa_earns_more_online():
    """500 episodes, eight seeds: Q-learning's greedy path is the optimal 13-step one in at least 7, and Sarsa
    earns more than Q-learning online (last 100 episodes, epsilon = 0.1) in at least 6 (S&B Example 6.6).
    Measured over seed offsets 0-20: optimal in 147 of 147 single runs, Sarsa ahead in 133 of 136 (6 of 8 then
    fails about 0.06 % of the time)."""
    optimal, sarsa_wins = [], []
    for s in seeds(*range(8)):
        q_res, s_res = cliff_run(q_learning, s), cliff_run(sarsa, s)
        ep = rollout("CliffWalking-v1", q_res.greedy_policy(), max_steps=100)
        optimal.append(ep.terminated and ep.length == 13 and ep.total_reward == -13)
        sarsa_wins.append(s_res.episode_returns[-100:].mean() - q_res.episode_returns[-100:].mean())
    assert_k_of_n(optimal, bool, 7, "Q-learning's greedy path is optimal")
    assert_k_of_n(sarsa_wins, lambda d: d > 0, 6, "Sarsa's online return minus Q-learning's")


@pytest.mark.learning
@pytest.mark.numpy_only
def test_sarsa_greedy_path_keeps_away_from_the_cliff():
    """Sarsa's greedy path reaches the goal by a longer, safer route than the 13-step edge, in 2 of up to 6 seeds
    (measured over seed offsets 0-20 and a 30-seed scan: safe in 66 of 79 single runs, p = 0.84, so 2 of 6 fails
    about 0.1 % of the time)."""
    def safe(s):
        ep = rollout("CliffWalking-v1", cliff_run(sarsa, s).greedy_policy(), max_steps=100)
        return ep.terminated and ep.length > 13 and ep.total_reward > -100
    assert_k_of_n((safe(s) for s in seeds(*range(6))), bool, 2, "Sarsa's greedy path is safe")


@pytest.mark.learning
@pytest.mark.numpy_only
def test_frozenlake_q_learning_with_decaying_epsilon_is_near_optimal():
    """5,000 episodes with epsilon decaying to 0.01: the greedy policy is worth >= 95% of V* in 2 of up to 4 seeds
    (measured over seed offsets 0-20: 42 of 44 single runs; one reached 61 %; 2 of 4 fails about 0.05 %)."""
    mdp = FiniteMDP.from_gymnasium("FrozenLake-v1", gamma=0.99)
    V_star, _ = value_iteration(mdp)

    def value_ratio(s):
        res = q_learning("FrozenLake-v1", episodes=5000, alpha=0.1, gamma=0.99,
                         epsilon=linear_decay(1.0, 0.01, 4000), seed=s)
        return policy_evaluation(mdp, res.greedy_policy())[0] / V_star[0]
    assert_k_of_n((value_ratio(s) for s in seeds(0, 1, 2, 3)), lambda v: v >= 0.95, 2, "greedy value / optimal value")


@pytest.mark.learning
@pytest.mark.numpy_only
def test_monte_carlo_control_learns_cliffwalking_safely():
    """MC control (300 episodes, epsilon = 0.1): returns improve in every run, and the greedy policy reaches the
    goal in at least 1 of up to 7 seeds. Measured (seed offsets 0-20 and a 10-seed scan): returns improved in
    every run, but the greedy policy reached the goal in only 37 of 67 single runs (p = 0.55; 13 of 20 at 300
    episodes, 14 of 20 at 600): where an epsilon-soft policy rarely went, the greedy one can loop. 1 of 7 then
    fails about 0.4 % of the time."""
    def reaches_goal(s):
        res = monte_carlo_control("CliffWalking-v1", episodes=300, gamma=1.0, epsilon=0.1, seed=s,
                                  max_episode_steps=500)
        assert res.episode_returns[-50:].mean() > res.episode_returns[:50].mean(), f"seed {s}: no improvement"
        return rollout("CliffWalking-v1", res.greedy_policy(), max_steps=200).terminated
    assert_k_of_n((reaches_goal(s) for s in seeds(*range(7))), bool, 1, "MC control's greedy policy reaches the goal")


def test_mc_prediction_matches_the_model():
    mdp = FiniteMDP.from_gymnasium("FrozenLake-v1", gamma=0.9)
    _, policy = value_iteration(mdp)
    Q_true = bellman_backup(mdp, policy_evaluation(mdp, policy))
    for first_visit in (True, False):
        no_limit = lambda: gym.make("FrozenLake-v1", max_episode_steps=10_000)  # noqa: E731 - no truncation bias
        Q = mc_prediction(no_limit, policy, episodes=3000, gamma=0.9, first_visit=first_visit, seed=0)
        s0, a0 = 0, policy[0]
        assert Q[s0, a0] == pytest.approx(Q_true[s0, a0], abs=0.02)


@pytest.mark.parametrize("fn", CONTROL + [monte_carlo_control])
def test_same_seed_same_numbers(fn):
    a = fn("FrozenLake-v1", episodes=200, seed=7)
    b = fn("FrozenLake-v1", episodes=200, seed=7)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.episode_returns, b.episode_returns)
    c = fn("FrozenLake-v1", episodes=200, seed=8)
    assert not np.array_equal(a.episode_lengths, c.episode_lengths)


class ScaledReward(gym.Wrapper):
    """CliffWalking with its reward times 0.1, returned as a numpy float32 or as the same value in float64."""

    def __init__(self, dtype):
        super().__init__(gym.make("CliffWalking-v1"))
        self.dtype = dtype

    def step(self, action):
        obs, r, terminated, truncated, info = self.env.step(action)
        return obs, self.dtype(np.float32(r) * np.float32(0.1)), terminated, truncated, info


@pytest.mark.parametrize("fn", CONTROL)
def test_a_float32_reward_is_learned_from_in_float64(fn):
    # numpy 2 keeps float32 + Python float in float32: without float(r) the targets and returns lost digits
    a = fn(ScaledReward(np.float32), episodes=20, seed=0)
    b = fn(ScaledReward(np.float64), episodes=20, seed=0)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.episode_returns, b.episode_returns)


@pytest.mark.parametrize("fn", CONTROL)
def test_result_shapes_and_snapshots(fn):
    res = fn("Taxi-v4", episodes=30, seed=0, snapshot_every=10, max_episode_steps=200)
    assert res.q.shape == (500, 6)
    assert res.episode_returns.shape == res.episode_lengths.shape == (30,)
    assert res.q_snapshots.shape == (3, 500, 6)
    np.testing.assert_array_equal(res.snapshot_episodes, [10, 20, 30])
    np.testing.assert_array_equal(res.q_snapshots[-1], res.q)
    assert res.greedy_policy().shape == (500,) and res.greedy_policy().dtype.kind == "i"
    assert res.episode_lengths.max() <= 200


def test_terminal_transitions_do_not_bootstrap():
    # One step from state 0 ends the episode with reward 1: Q(0, a) must approach 1, whatever Q(1, .) holds.
    class OneStep(gym.Env):
        observation_space = gym.spaces.Discrete(2)
        action_space = gym.spaces.Discrete(1)

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            return 0, {}

        def step(self, action):
            return 1, 1.0, True, False, {}

    for fn in CONTROL:
        res = fn(OneStep(), episodes=50, alpha=0.5, gamma=1.0, epsilon=0.0)
        assert res.q[0, 0] == pytest.approx(1.0) and res.q[1, 0] == 0.0


def test_epsilon_greedy_breaks_ties_at_random():
    rng = np.random.default_rng(0)
    picks = np.array([epsilon_greedy(np.array([1.0, 3.0, 3.0, 0.0]), 0.0, rng) for _ in range(2000)])
    assert set(picks) == {1, 2} and abs(np.mean(picks == 1) - 0.5) < 0.05
    uniform = np.bincount([epsilon_greedy(np.zeros(4) + np.arange(4), 1.0, rng) for _ in range(4000)], minlength=4)
    assert np.all(np.abs(uniform / 4000 - 0.25) < 0.03)
    row = np.array([1.0, 3.0, 3.0, 0.0])
    np.testing.assert_allclose(epsilon_greedy_probs(row, 0.2), [0.05, 0.45, 0.45, 0.05])
    # Expected Sarsa's shortcut: E_pi[Q] = epsilon * mean(Q) + (1 - epsilon) * max(Q)
    assert epsilon_greedy_probs(row, 0.2) @ row == pytest.approx(0.2 * row.mean() + 0.8 * row.max())


def test_first_and_every_visit_bookkeeping():
    states, actions = np.array([0, 1, 0, 0]), np.array([1, 0, 1, 0])
    np.testing.assert_array_equal(visit_mask(states, actions, 2, first_visit=True), [True, True, False, True])
    N, S = np.zeros((2, 2)), np.zeros((2, 2))
    accumulate(N, S, states, actions, [1.0, 1.0, 1.0, 1.0], 1.0, first_visit=False)
    assert N[0, 1] == 2 and S[0, 1] == 4 + 2  # G_0 = 4 and G_2 = 2 both count
    N, S = np.zeros((2, 2)), np.zeros((2, 2))
    accumulate(N, S, states, actions, [1.0, 1.0, 1.0, 1.0], 1.0, first_visit=True)
    assert N[0, 1] == 1 and S[0, 1] == 4


@pytest.mark.parametrize("kwargs, error, message", [
    ({"alpha": 1.5}, ValueError, "alpha must be in \\[0, 1\\]"),
    ({"epsilon": -0.1}, ValueError, "epsilon must be in \\[0, 1\\]"),
    ({"gamma": 2.0}, ValueError, "gamma must be in \\[0, 1\\]"),
    ({"episodes": 0}, ValueError, "episodes must be an integer >= 1"),
    ({"epsilon": lambda episode: 2.0}, ValueError, "epsilon\\(0\\) must be in"),
])
def test_bad_hyper_parameters_are_named(kwargs, error, message):
    with pytest.raises(error, match=message):
        q_learning("FrozenLake-v1", **{"episodes": 10, **kwargs})


@pytest.mark.parametrize("fn", CONTROL + [monte_carlo_control])
def test_non_discrete_env_is_rejected_naming_the_space(fn):
    with pytest.raises(TypeError, match="CartPole-v1 has observation space Box"):
        fn("CartPole-v1", episodes=1)
    with pytest.raises(TypeError, match="action space Box"):
        fn(_box_action_env, episodes=1)


def _box_action_env():
    class BoxAction(gym.Env):
        observation_space = gym.spaces.Discrete(3)
        action_space = gym.spaces.Box(-1.0, 1.0, (1,))
    return BoxAction()


def test_mc_prediction_warns_about_truncated_episodes():
    uniform = np.full((16, 4), 0.25)
    with pytest.warns(UserWarning, match="were truncated.*bias Q"):
        mc_prediction("FrozenLake-v1", uniform, episodes=50, gamma=0.99, max_episode_steps=4, seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no truncation, no warning
        mc_prediction(lambda: gym.make("FrozenLake-v1", max_episode_steps=10_000), uniform, episodes=50, gamma=0.99)

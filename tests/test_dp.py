"""Dynamic programming: the three solvers agree with each other and with the linear algebra."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from irl_course import rollout
from irl_course.tabular import (
    FiniteMDP,
    bellman_backup,
    gridworld,
    policy_evaluation,
    policy_iteration,
    state_distributions,
    value_iteration,
)


@pytest.fixture(scope="module")
def frozenlake():
    return FiniteMDP.from_gymnasium("FrozenLake-v1", gamma=0.99)


def test_value_and_policy_iteration_agree_on_frozenlake(frozenlake):
    V_vi, pi_vi = value_iteration(frozenlake)
    V_pi, pi_pi = policy_iteration(frozenlake)
    assert np.max(np.abs(V_vi - V_pi)) < 1e-6
    for V, pi in ((V_vi, pi_vi), (V_pi, pi_pi)):
        exact = policy_evaluation(frozenlake, pi, method="exact")
        assert np.max(np.abs(exact - V)) < 1e-6
    # V* satisfies the Bellman optimality equation
    np.testing.assert_allclose(bellman_backup(frozenlake, V_vi).max(axis=1), V_vi, atol=1e-6)


def test_iterative_and_exact_evaluation_agree_for_a_stochastic_policy(frozenlake):
    uniform = np.full((16, 4), 0.25)
    exact = policy_evaluation(frozenlake, uniform, method="exact")
    iterative = policy_evaluation(frozenlake, uniform, method="iterative", tol=1e-12)
    np.testing.assert_allclose(exact, iterative, atol=1e-9)
    assert exact[frozenlake.terminal].max() == 0.0
    assert 0 < exact[0] < 0.05  # a random walker rarely reaches the goal


def test_deterministic_policy_equals_its_one_hot_stochastic_form(frozenlake):
    policy = np.random.default_rng(1).integers(0, 4, size=16)
    np.testing.assert_allclose(policy_evaluation(frozenlake, policy), policy_evaluation(frozenlake, np.eye(4)[policy]))


def test_cliffwalking_optimal_path_costs_13():
    mdp = FiniteMDP.from_gymnasium("CliffWalking-v1", gamma=1.0)
    V, policy = value_iteration(mdp)
    assert V[36] == pytest.approx(-13.0)
    ep = rollout("CliffWalking-v1", policy, seed=0, max_steps=100)
    assert ep.terminated and ep.length == 13 and ep.total_reward == -13


def test_sparse_gridworld_solvers_agree():
    mdp = gridworld(30, 30, slip=0.1, gamma=0.95, sparse=True)
    V_vi, pi = value_iteration(mdp, tol=1e-9)
    V_pi, _ = policy_iteration(mdp)
    np.testing.assert_allclose(V_vi, V_pi, atol=1e-6)
    np.testing.assert_allclose(policy_evaluation(mdp, pi, method="exact"),
                               policy_evaluation(mdp, pi, method="iterative", tol=1e-12), atol=1e-8)


def test_deterministic_gridworld_value_is_minus_manhattan_distance():
    mdp = gridworld(4, 5, gamma=1.0, sparse=False)
    V, _ = value_iteration(mdp)
    r, c = np.divmod(np.arange(20), 5)
    np.testing.assert_allclose(V, -((3 - r) + (4 - c)))


def test_improper_policy_with_gamma_one_is_explained():
    mdp = gridworld(3, 3, gamma=1.0, sparse=False)
    always_left = np.zeros(9, dtype=int)  # never reaches the bottom-right goal
    with pytest.raises(ValueError, match="improper"):
        policy_evaluation(mdp, always_left)
    with pytest.raises(RuntimeError, match="did not converge"):
        policy_evaluation(mdp, always_left, method="iterative", max_iter=200)


@pytest.mark.parametrize("policy, message", [
    (np.zeros(16), "int array"),
    (np.full(16, 4), "actions must lie in"),
    (np.full((16, 4), 0.3), "sum to 1"),
    (np.zeros((4, 4), dtype=int), "expected \\(16,\\)"),
])
def test_bad_policies_are_rejected(frozenlake, policy, message):
    with pytest.raises((ValueError, TypeError), match=message):
        policy_evaluation(frozenlake, policy)


def test_value_iteration_tolerance_is_the_accuracy(frozenlake):
    V_star, _ = policy_iteration(frozenlake)
    for tol in (1e-3, 1e-6):
        V, _ = value_iteration(frozenlake, tol=tol)
        assert np.max(np.abs(V - V_star)) <= tol


def test_residuals_shrink_geometrically(frozenlake):
    residuals = []
    value_iteration(frozenlake, residuals=residuals)
    r = np.asarray(residuals)
    assert np.all(r[1:] <= r[:-1] * 0.99 + 1e-15)  # a gamma-contraction never grows


def test_state_distributions_predict_success_within_the_time_limit(frozenlake):
    _, policy = value_iteration(frozenlake)
    d = state_distributions(frozenlake, policy, 100)
    np.testing.assert_allclose(d.sum(axis=1), 1.0)
    predicted = d[-1, 15]
    env = gym.make("FrozenLake-v1")  # 100-step TimeLimit
    wins = np.mean([rollout(env, policy, seed=i).total_reward for i in range(600)])
    assert abs(wins - predicted) < 4 * np.sqrt(predicted * (1 - predicted) / 600)


def test_policy_iteration_explains_an_improper_start():
    mdp = gridworld(3, 3, gamma=1.0, sparse=False)
    with pytest.raises(ValueError, match="pass policy="):
        policy_iteration(mdp)
    down_then_right = np.where(np.arange(9) < 6, 1, 2)  # down to the last row, then right: proper
    V, _ = policy_iteration(mdp, policy=down_then_right)
    assert V[0] == pytest.approx(-4.0)

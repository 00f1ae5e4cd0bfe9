import numpy as np
import pytest

from irl_course.irl.demonstrations import collect
from irl_course.irl.features import one_hot
from irl_course.irl.gridworlds import windy_gridworld
from irl_course.irl.lp_irl import (
    LPError,
    lp_irl_finite,
    lp_irl_sampled,
    optimal_actions,
    sampled_lp_step,
    solve_lp,
    value_iteration_solver,
)
from irl_course.tabular import FiniteMDP, value_iteration

GOAL = 4  # top-right cell of Ng and Russell's 5x5 grid


def windy_expert():
    reward = np.zeros(25)
    reward[GOAL] = 1.0
    mdp = windy_gridworld(5, 5, wind=0.3, gamma=0.9, reward=reward)
    _, pi = value_iteration(mdp)
    return mdp, pi


@pytest.mark.parametrize("l1_penalty", [0.0, 1.05])
def test_windy_gridworld_recovers_goal_and_explains_expert(l1_penalty):
    mdp, pi = windy_expert()
    res = lp_irl_finite(mdp, pi, l1_penalty=l1_penalty, r_max=1.0)
    assert np.isclose(res.reward[GOAL], res.reward.max())           # the goal attains the max
    ok = optimal_actions(mdp, res.reward)
    assert ok[np.arange(25), pi].all()                              # expert action optimal everywhere
    assert np.all(res.margins >= -1e-9)


def test_l1_penalty_sparsifies():
    mdp, pi = windy_expert()
    plain = lp_irl_finite(mdp, pi, l1_penalty=0.0).reward
    sparse = lp_irl_finite(mdp, pi, l1_penalty=1.05).reward
    assert np.sum(np.abs(sparse) > 1e-6) <= np.sum(np.abs(plain) > 1e-6) - 5
    assert np.argmax(sparse) == GOAL


def test_unbounded_and_infeasible_lp_raise():
    mdp, pi = windy_expert()
    with pytest.raises(LPError, match="unbounded"):
        lp_irl_finite(mdp, pi, r_max=None)
    with pytest.raises(LPError, match="infeasible"):
        solve_lp(np.array([1.0]), np.array([[1.0], [-1.0]]), np.array([-1.0, -1.0]), [(None, None)], what="x")


def test_bad_expert_policy():
    mdp, _ = windy_expert()
    with pytest.raises(ValueError, match="expert_policy"):
        lp_irl_finite(mdp, np.zeros(24, dtype=int))


def test_sampled_lp_irl_on_cliffwalking_finds_expert_path():
    mdp = FiniteMDP.from_gymnasium("CliffWalking-v1", gamma=0.99)
    _, pi_E = value_iteration(mdp)
    expert = collect("CliffWalking-v1", pi_E, episodes=1, seed=0, max_steps=100)
    solver = value_iteration_solver(mdp, np.eye(48))
    res = lp_irl_sampled("CliffWalking-v1", one_hot(48), expert, solver=solver, iterations=10, gamma=0.99,
                         episodes=1, max_steps=100, seed=0, progress=False)
    assert res.history["w"].shape == (10, 48) and np.all(np.abs(res.w) <= 1 + 1e-9)
    path = collect("CliffWalking-v1", res.policy, episodes=1, seed=0, max_steps=100).observations
    np.testing.assert_array_equal(path, expert.observations)


def test_sampled_rejects_empty_or_wrong_features():
    mdp = FiniteMDP.from_gymnasium("CliffWalking-v1", gamma=0.99)
    expert = collect("CliffWalking-v1", np.zeros(48, dtype=int), episodes=1, seed=0, max_steps=5)
    with pytest.raises(TypeError, match="Trajectories"):
        lp_irl_sampled("CliffWalking-v1", one_hot(48), [], solver=value_iteration_solver(mdp, np.eye(48)))
    with pytest.raises(ValueError, match="must map a batch"):
        lp_irl_sampled("CliffWalking-v1", lambda s: np.ones(3), expert, solver=value_iteration_solver(mdp, np.eye(48)))


def test_positive_distance_features_collapse_to_equal_weights():
    """The thesis' [-0.577, -0.577, -0.577]: if mu_E < mu_j in every component, the LP picks the corner."""
    mdp = FiniteMDP.from_gymnasium("CliffWalking-v1", gamma=0.99)
    _, pi = value_iteration(mdp)
    rows, cols = np.divmod(np.arange(48), 12)
    dist = np.stack([np.abs(rows - r) + np.abs(cols - c) for r, c in [(3, 11), (2, 3), (2, 8)]], axis=1).astype(float)
    from irl_course.irl.features import exact_feature_expectations
    mu_E = exact_feature_expectations(mdp, pi, dist)
    rng = np.random.default_rng(0)
    mus = np.array([exact_feature_expectations(mdp, rng.integers(4, size=48), dist) for _ in range(5)])
    assert np.all(mu_E < mus)
    w = sampled_lp_step(mu_E, mus, 1.0)
    np.testing.assert_allclose(w / np.linalg.norm(w), -np.ones(3) / np.sqrt(3), atol=1e-9)

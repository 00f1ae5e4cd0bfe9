import numpy as np
import pytest

from irl_course.irl.demonstrations import collect
from irl_course.irl.features import (
    exact_feature_expectations,
    feature_expectations,
    gaussian_rbf,
    linear_reward_mdp,
    occupancy,
    one_hot,
)
from irl_course.irl.gridworlds import windy_gridworld
from irl_course.tabular import gridworld, policy_evaluation, value_iteration


def test_one_hot_and_rbf_shapes():
    phi = one_hot(5)
    np.testing.assert_array_equal(phi(np.array([0, 4])), np.eye(5)[[0, 4]])
    with pytest.raises(TypeError):
        phi(np.array([0.5]))
    rbf = gaussian_rbf([-1.2, -0.07], [0.6, 0.07], 5)
    out = rbf(np.array([[-1.2, -0.07], [0.6, 0.07]]))
    assert out.shape == (2, 25) and np.isclose(out[0, 0], 1.0) and np.isclose(out[1, -1], 1.0)
    with pytest.raises(ValueError, match="shape"):
        rbf(np.zeros((3, 3)))


def test_feature_expectations_by_hand():
    tr = collect(lambda: __import__("gymnasium").make("FrozenLake-v1", is_slippery=False), np.array([2] * 16),
                 episodes=1, seed=0, max_steps=3)
    # right, right, right from 0: states 0, 1, 2, 3
    mu = feature_expectations(tr, one_hot(16), 0.5)
    assert np.allclose(mu[:4], [1.0, 0.5, 0.25, 0.125]) and np.allclose(mu[4:], 0)


def test_wrong_feature_shape_is_named():
    tr = collect("FrozenLake-v1", None, episodes=2, seed=0, max_steps=5)
    with pytest.raises(ValueError, match="must map a batch"):
        feature_expectations(tr, lambda s: np.ones(3), 0.9)
    with pytest.raises(ValueError, match="NaN"):
        feature_expectations(tr, lambda s: np.full((len(s), 2), np.nan), 0.9)


def test_exact_matches_value_and_samples():
    mdp = windy_gridworld(4, 4, wind=0.3, gamma=0.9)
    Phi = np.random.default_rng(0).normal(size=(16, 3))
    w = np.array([1.0, -0.5, 0.2])
    m = linear_reward_mdp(mdp, Phi, w)
    _, pi = value_iteration(m)
    mu = exact_feature_expectations(mdp, pi, Phi)
    assert np.isclose(w @ mu, mdp.initial @ policy_evaluation(m, pi))  # V^pi = w . mu
    # with terminal states: the terminal's features count once
    g = gridworld(3, 3, gamma=0.9)
    Phi = np.eye(9)
    _, pi = value_iteration(g)
    d = occupancy(g, pi)
    assert np.isclose(d[8], 0.9 ** 4)  # start (0,0) reaches the goal in 4 steps, counted once
    w = np.arange(9.0)
    assert np.isclose(w @ exact_feature_expectations(g, pi, Phi),
                      g.initial @ policy_evaluation(linear_reward_mdp(g, Phi, w), pi))


def test_occupancy_sparse_equals_dense():
    mdp = windy_gridworld(5, 5, gamma=0.95)
    sparse = windy_gridworld(5, 5, gamma=0.95, sparse=True)
    pi = np.random.default_rng(1).integers(4, size=25)
    np.testing.assert_allclose(occupancy(mdp, pi), occupancy(sparse, pi), atol=1e-12)
    assert np.isclose(occupancy(mdp, pi).sum(), 1 / (1 - 0.95))


def test_rbf_feature_expectations_on_continuous_observations():
    rbf = gaussian_rbf([-1.2, -0.07], [0.6, 0.07], 4)
    tr = collect("MountainCar-v0", None, episodes=2, seed=0, max_steps=30)
    mu = feature_expectations(tr, rbf, 0.9)
    assert mu.shape == (16,) and np.all(mu > 0)
    assert mu.sum() <= 16 * (1 - 0.9 ** 31) / (1 - 0.9)  # each bump is at most 1 per step

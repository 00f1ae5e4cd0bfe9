"""FiniteMDP: construction from arrays and Gymnasium, validation messages, sparse storage."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import scipy.sparse as sp

from irl_course.tabular import FiniteMDP, discounted_return, gridworld, returns_to_go


def two_state():
    P = np.zeros((2, 2, 2))
    P[0, 0, 0] = P[0, 1, 1] = P[1, 0, 1] = P[1, 1, 0] = 1.0
    return P, np.array([[1.0, 0.0], [2.0, 0.0]])


def test_from_arrays_exposes_shapes():
    P, R = two_state()
    mdp = FiniteMDP(P, R, 0.9)
    assert (mdp.n_states, mdp.n_actions) == (2, 2)
    assert mdp.P.shape == (2, 2, 2) and mdp.R.shape == (2, 2)
    np.testing.assert_allclose(mdp.initial, [0.5, 0.5])
    assert not mdp.terminal.any()


@pytest.mark.parametrize("gamma", [-0.1, 1.5, float("nan"), "0.9", True])
def test_gamma_outside_unit_interval_is_rejected(gamma):
    P, R = two_state()
    with pytest.raises(ValueError, match="gamma must be a number in \\[0, 1\\]"):
        FiniteMDP(P, R, gamma)


def test_rows_not_summing_to_one_are_named():
    P, R = two_state()
    P[1, 0, 1] = 0.7
    with pytest.raises(ValueError, match=r"rows must sum to 1.*P\[1, 0, :\]\) = 0.7"):
        FiniteMDP(P, R, 0.9)


def test_negative_probabilities_are_named():
    P, R = two_state()
    P[0, 1] = [-0.5, 1.5]
    with pytest.raises(ValueError, match=r"negative probabilities.*P\[0, 1, :\]"):
        FiniteMDP(P, R, 0.9)


@pytest.mark.parametrize("P_shape, R_shape, message", [
    ((2, 2, 3), (2, 2), "P must have shape"),
    ((2, 3, 2), (2, 2), "P must have shape"),
    ((2, 2, 2), (2,), "R must have shape"),
])
def test_mismatched_shapes_are_rejected(P_shape, R_shape, message):
    P = np.full(P_shape, 1.0 / P_shape[-1])
    with pytest.raises(ValueError, match=message):
        FiniteMDP(P, np.zeros(R_shape), 0.9)


def test_bad_terminal_and_initial_are_rejected():
    P, R = two_state()
    with pytest.raises(ValueError, match="terminal must be a boolean mask of shape"):
        FiniteMDP(P, R, 0.9, terminal=[True])
    with pytest.raises(ValueError, match="probability distribution"):
        FiniteMDP(P, R, 0.9, initial=[0.7, 0.7])


def test_terminal_states_become_absorbing_and_reward_free():
    P, R = two_state()
    mdp = FiniteMDP(P, R, 0.9, terminal=[False, True])
    np.testing.assert_array_equal(mdp.P[1], [[0, 1], [0, 1]])
    np.testing.assert_array_equal(mdp.R[1], [0, 0])
    np.testing.assert_allclose(mdp.initial, [1.0, 0.0])


def test_from_gymnasium_frozenlake():
    mdp = FiniteMDP.from_gymnasium("FrozenLake-v1", gamma=0.99)
    assert (mdp.n_states, mdp.n_actions, mdp.gamma) == (16, 4, 0.99)
    assert mdp.grid_shape == (4, 4)
    assert mdp.terminal.sum() == 5  # four holes and the goal
    np.testing.assert_allclose(mdp.P[14, 2, 15], 1 / 3)  # slippery: each of three moves 1/3
    np.testing.assert_allclose(mdp.R[14, 2], 1 / 3)      # reward 1 on reaching the goal
    np.testing.assert_allclose(mdp.initial, np.eye(16)[0])


def test_from_gymnasium_accepts_factory_and_instance():
    a = FiniteMDP.from_gymnasium(lambda: gym.make("CliffWalking-v1"), gamma=1.0)
    b = FiniteMDP.from_gymnasium(gym.make("CliffWalking-v1"), gamma=1.0)
    np.testing.assert_array_equal(a.P, b.P)
    assert a.grid_shape == (4, 12) and a.initial[36] == 1.0 and a.terminal[47]
    assert a.R[36, 1] == -100  # stepping into the cliff


def test_from_gymnasium_taxi():
    mdp = FiniteMDP.from_gymnasium("Taxi-v4")
    assert (mdp.n_states, mdp.n_actions) == (500, 6) and mdp.terminal.sum() == 4


def test_from_gymnasium_rejects_continuous_env_naming_the_space():
    with pytest.raises(TypeError, match=r"CartPole-v1 has observation space Box.*Discrete"):
        FiniteMDP.from_gymnasium("CartPole-v1")


def test_from_gymnasium_rejects_discrete_env_without_model():
    class NoModel(gym.Env):
        observation_space = gym.spaces.Discrete(3)
        action_space = gym.spaces.Discrete(2)

    with pytest.raises(TypeError, match="no transition table"):
        FiniteMDP.from_gymnasium(NoModel())


def test_sparse_and_dense_storage_agree():
    dense = gridworld(5, 6, slip=0.2, sparse=False)
    sparse = gridworld(5, 6, slip=0.2, sparse=True)
    assert sparse.is_sparse and not dense.is_sparse
    np.testing.assert_allclose(sparse.to_dense().P, dense.P)
    with pytest.raises(AttributeError, match="P_flat"):
        sparse.P
    assert sp.issparse(gridworld(60, 60).P_flat)  # 3,600 states: sparse by default


def test_gridworld_moves():
    mdp = gridworld(3, 4, sparse=False)
    assert mdp.P[0, 2, 1] == 1.0   # right from (0, 0) to (0, 1)
    assert mdp.P[0, 0, 0] == 1.0   # left into the wall: stay
    assert mdp.P[4, 3, 0] == 1.0   # up from (1, 0) to (0, 0)
    assert mdp.terminal[11] and mdp.R[0, 0] == -1.0


def test_returns():
    assert discounted_return([1, 1, 1], 0.5) == pytest.approx(1.75)
    assert discounted_return([], 0.9) == 0.0
    np.testing.assert_allclose(returns_to_go([1, 2, 3], 0.5), [1 + 1 + 0.75, 2 + 1.5, 3])
    rewards = np.random.default_rng(0).normal(size=20)
    G = returns_to_go(rewards, 0.9)
    assert G[0] == pytest.approx(discounted_return(rewards, 0.9))
    with pytest.raises(ValueError, match="gamma"):
        discounted_return([1.0], 1.1)


def test_gridworld_rejects_cells_outside_the_grid():
    with pytest.raises(ValueError, match="goal \\(0, 4\\) is not a cell of the 3x3 grid"):
        gridworld(3, 3, goal=(0, 4))
    with pytest.raises(ValueError, match="start"):
        gridworld(3, 3, start=(-1, 0))


def test_dense_mdp_owns_its_arrays():
    P, R = two_state()
    mdp = FiniteMDP(P, R, 0.9)
    P[0, 0, 0] = 5.0
    assert mdp.P[0, 0, 0] == 1.0

import numpy as np
import pytest
from portable import assert_k_of_n, seeds

from irl_course.irl.bc import (
    bc_loss,
    behaviour_cloning,
    first_episodes,
    state_action_pairs,
)
from irl_course.irl.demonstrations import Trajectories
from irl_course.irl.experts import load_expert
from irl_course.utils.envs import evaluate_policy


def test_shipped_experts_load_and_are_experts():
    cart = load_expert("cartpole")
    assert cart.n_episodes == 25 and cart.observations.dtype == np.float32
    assert cart.rewards.sum() / cart.n_episodes >= 475
    pend = load_expert("pendulum")
    assert pend.n_episodes == 25 and np.all(pend.lengths == 200)
    assert pend.rewards.sum() / pend.n_episodes > -250  # a random policy scores about -1200
    with pytest.raises(ValueError, match="unknown expert"):
        load_expert("mountaincar")


@pytest.mark.learning
def test_bc_cartpole_from_10_trajectories_reaches_90_percent_of_expert():
    """Cloning 10 expert trajectories reaches 90% of the expert's return in at least 2 of 3 seeds.

    Measured pass rate (seed offsets 0-10 under the base, generic, AVX2 and one-thread variants): 22 of 22 single runs."""
    expert = load_expert("cartpole")
    expert_return = expert.rewards.sum() / expert.n_episodes

    def fraction(s):
        result = behaviour_cloning(first_episodes(expert, 10), "CartPole-v1", epochs=30, seed=s, progress=False)
        assert result.history["loss"][-1] < result.history["loss"][0]
        return evaluate_policy(result.policy, "CartPole-v1", 10, 123)[0] / expert_return
    assert_k_of_n((fraction(s) for s in seeds(0, 1, 2)), lambda f: f >= 0.9, 2, "BC return / expert return")


@pytest.mark.learning
def test_bc_pendulum_gaussian_nll_beats_random():
    """Gaussian BC on 10 Pendulum demonstrations beats -900 in 2 of 3 seeds: random play scores about -1200, the
    expert about -140, and BC at this budget typically -570 to -770 (a threshold of -600 failed 2 offsets of
    the first 3 measured). Measured pass rate (seed offsets 0-10 under the base, generic, AVX2 and one-thread variants): 25 of 25 single runs."""
    expert = load_expert("pendulum")

    def mean_return(s):
        result = behaviour_cloning(first_episodes(expert, 10), "Pendulum-v1", epochs=40, seed=s, progress=False)
        a = result.policy(expert.observations[0])
        assert a.shape == (1,) and a.dtype == np.float32
        return evaluate_policy(result.policy, "Pendulum-v1", 5, 123)[0]
    assert_k_of_n((mean_return(s) for s in seeds(0, 1, 2)), lambda m: m > -900, 2, "BC mean return on Pendulum")


def test_bc_loss_matches_hand_computation():
    import torch

    logits = torch.tensor([[0.0, np.log(3.0)]])
    assert bc_loss(logits, torch.tensor([1])).item() == pytest.approx(-np.log(0.75))
    mean, a, log_std = torch.tensor([[0.0]]), torch.tensor([[1.0]]), torch.tensor([0.0])
    assert bc_loss(mean, a, log_std).item() == pytest.approx(0.5 + 0.5 * np.log(2 * np.pi))


def test_state_action_pairs_drop_last_observation():
    traj = Trajectories.from_episodes([np.arange(3.0)[:, None], np.arange(10.0, 12.0)[:, None]], [[0, 1], [1]])
    obs, act = state_action_pairs(traj)
    assert obs[:, 0].tolist() == [0.0, 1.0, 10.0] and act.tolist() == [0, 1, 1]


def test_bc_clear_errors():
    empty = Trajectories(np.zeros((1, 4), np.float32), np.zeros(0, np.int64), np.array([0]))
    with pytest.raises(ValueError, match="no \\(state, action\\) pairs"):
        behaviour_cloning(empty, "CartPole-v1", epochs=1)
    wrong_obs = Trajectories.from_episodes([np.zeros((3, 3))], [[0, 1]])
    with pytest.raises(ValueError, match="observations have shape"):
        behaviour_cloning(wrong_obs, "CartPole-v1", epochs=1)
    wrong_act = Trajectories.from_episodes([np.zeros((3, 4))], [[0, 5]])
    with pytest.raises(ValueError, match="outside"):
        behaviour_cloning(wrong_act, "CartPole-v1", epochs=1)
    with pytest.raises(ValueError, match="actions have shape"):
        behaviour_cloning(Trajectories.from_episodes([np.zeros((3, 3))], [np.zeros((2, 2))]), "Pendulum-v1", epochs=1)
    with pytest.raises(TypeError, match="Trajectories"):
        behaviour_cloning({"obs": 1}, "CartPole-v1", epochs=1)

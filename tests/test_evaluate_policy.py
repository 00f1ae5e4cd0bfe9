"""irl_course.evaluate_policy: one evaluation, one seed rule, for every policy of the course."""

import numpy as np
import pytest

from irl_course import evaluate_policy
from irl_course.utils.envs import HELDOUT_SEED, make_env


def lean(obs):        # a hand-made CartPole controller: push towards the side the pole leans to
    return int(obs[2] > 0)


def test_mean_and_std_of_the_episode_returns():
    mean, std = evaluate_policy(lean, "CartPole-v1", 5, 0)
    returns = evaluate_policy(lean, "CartPole-v1", 5, 0, return_episode_returns=True)
    assert isinstance(mean, float) and isinstance(std, float)
    assert returns.shape == (5,) and mean == returns.mean() and std == returns.std()
    assert mean > 20                               # lean-following beats random play (about 22) on average
    assert evaluate_policy(lean, "CartPole-v1", 5, 0) == (mean, std)      # the same seed, the same score


def test_episode_i_starts_from_seed_plus_i():
    starts = []

    def first_obs(obs):
        starts.append(np.asarray(obs).copy())
        return 0

    evaluate_policy(first_obs, "CartPole-v1", 3, 42, max_steps=1)
    env = make_env("CartPole-v1")
    for i, start in enumerate(starts):
        np.testing.assert_array_equal(start, env.reset(seed=42 + i)[0])


def test_the_default_seed_is_the_heldout_one():
    np.testing.assert_array_equal(evaluate_policy(lean, "CartPole-v1", 4, return_episode_returns=True),
                                  evaluate_policy(lean, "CartPole-v1", 4, HELDOUT_SEED, return_episode_returns=True))


def test_random_actions_are_seeded_too():
    a = evaluate_policy(None, "Pendulum-v1", 2, 7, return_episode_returns=True)
    np.testing.assert_array_equal(a, evaluate_policy(None, "Pendulum-v1", 2, 7, return_episode_returns=True))
    assert not np.array_equal(a, evaluate_policy(None, "Pendulum-v1", 2, 8, return_episode_returns=True))


@pytest.mark.parametrize("n", [0, -1, 2.5, True])
def test_a_bad_episode_count_is_one_clear_error(n):
    with pytest.raises(ValueError, match="n_episodes must be a positive integer"):
        evaluate_policy(lean, "CartPole-v1", n)

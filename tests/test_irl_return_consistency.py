"""The continuous IRL loop: the return the inner RL solver maximises must be w . mu, with mu as the loop measures it.

The solver trains on ``wrapped_env`` (reward w . phi of the state left, and of the action for Pendulum); the
loop compares policies by w . mu with mu from ``expert_feature_expectations`` (the expert) and
``rollout_evaluator`` (every new policy). On the same recorded rollouts the wrapped env's discounted return
G_0 = sum_t gamma^t R_{t+1} (``discounted_return``) must equal w . mu, for episodes that reach a terminal state
and for episodes cut by the time limit.
"""

import numpy as np
import pytest

from irl_course.irl import continuous_irl as cirl
from irl_course.irl.demonstrations import collect
from irl_course.tabular import discounted_return

GAMMA = 0.99
# Both sides read the same float32 observations and compute in float64; only the order of the sums differs.
RTOL, ATOL = 1e-9, 1e-9


def push_right(obs):
    return 2


def wrapped_return(env_id, features, w, policy, *, uses_actions, episodes, seed):
    """Mean discounted return of ``policy`` on the wrapped env (reset seeds seed, seed + 1, ...), and the rollouts."""
    env = cirl.wrapped_env(env_id, features, w, uses_actions=uses_actions)
    runs = collect(env, policy, episodes=episodes, seed=seed)
    starts = np.concatenate([[0], np.cumsum(runs.lengths)])
    returns = [discounted_return(runs.rewards[a:b], GAMMA) for a, b in zip(starts[:-1], starts[1:])]
    return float(np.mean(returns)), runs


CASES = {
    # MountainCar, state features phi(s): the expert reaches the flag (terminated), pushing right never does (truncated)
    "mountaincar expert": ("MountainCar-v0", False, cirl.energy_pumping_policy, True),
    "mountaincar push right": ("MountainCar-v0", False, push_right, False),
    # Pendulum, state-action features phi(s, a): always truncated at 200 steps
    "pendulum brake": ("Pendulum-v1", True, cirl.pendulum_brake_policy, False),
}


def features_of(env_id):
    return cirl.pendulum_features if env_id == "Pendulum-v1" else cirl.mountaincar_features(10, sigma=0.5)


@pytest.mark.parametrize("case", list(CASES))
def test_wrapped_return_equals_w_dot_expert_mu(case):
    env_id, uses_actions, policy, terminates = CASES[case]
    features = features_of(env_id)
    w = np.random.default_rng(0).uniform(-1.0, 1.0, features.n_features)
    G, runs = wrapped_return(env_id, features, w, policy, uses_actions=uses_actions, episodes=2, seed=3)
    assert bool(runs.terminated.all()) == terminates          # both kinds of episode end are covered
    mu = cirl.expert_feature_expectations(runs, features, GAMMA, uses_actions=uses_actions)
    np.testing.assert_allclose(w @ mu, G, rtol=RTOL, atol=ATOL,
                               err_msg=f"{case}: w . mu of the loop differs from the wrapped env's discounted return")


@pytest.mark.parametrize("case", list(CASES))
def test_wrapped_return_equals_w_dot_evaluator_mu(case):
    """rollout_evaluator's first call rolls out on the true env with reset seeds seed + 1000, seed + 1001, ..."""
    env_id, uses_actions, policy, _ = CASES[case]
    features = features_of(env_id)
    w = np.random.default_rng(1).uniform(-1.0, 1.0, features.n_features)
    evaluate = cirl.rollout_evaluator(env_id, features, GAMMA, episodes=2, seed=0, uses_actions=uses_actions)
    mu = evaluate(policy)
    G, _ = wrapped_return(env_id, features, w, policy, uses_actions=uses_actions, episodes=2, seed=1_000)
    np.testing.assert_allclose(w @ mu, G, rtol=RTOL, atol=ATOL, err_msg=f"{case}: w . mu of the evaluator "
                               "differs from the wrapped env's discounted return")

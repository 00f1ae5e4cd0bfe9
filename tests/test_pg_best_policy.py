"""result.best_policy of the policy-gradient trainers and GAIL (issue 20, item 3), and the held-out seed rule."""

import numpy as np
import pytest
import torch

from irl_course import evaluate_policy
from irl_course.deep.distributions import make_policy
from irl_course.deep.pg_common import HELDOUT_SEED, Evaluator, frozen_policy
from irl_course.deep.ppo import ppo
from irl_course.deep.trpo import trpo
from irl_course.deep.vpg import vpg
from irl_course.irl.bc import first_episodes
from irl_course.irl.experts import load_expert
from irl_course.irl.gail import EVAL_SEEDS_FROM, gail


def push_left(obs):
    return 0


def balance(obs):  # a hand-made controller: push towards the side the pole falls to
    return int(obs[2] + obs[3] > 0)


def test_evaluator_keeps_the_last_policy_with_the_highest_mean():
    # evaluations of: bad, good, bad, good again (a tie with step 2), bad: best is step 4's copy (a tie keeps the
    # later one), not step 2's, and not the last evaluation's
    current = {}
    evaluator = Evaluator(None, "CartPole-v1", 1, 3, eval_seed=10_000, snapshot=lambda: current["label"])
    for step, (label, policy) in enumerate([("left", push_left), ("balance", balance), ("left", push_left),
                                            ("balance", balance), ("left", push_left)], start=1):
        current["label"] = f"{label}@{step}"
        evaluator.maybe(step, policy)
    returns = np.array(evaluator.returns).mean(axis=1)   # evaluator.returns: each evaluation's 3 episode returns
    assert returns[1] == returns[3] > returns[0] == returns[2] == returns[4]
    assert evaluator.best_policy == "balance@4" and evaluator.best_step == 4
    assert evaluator.best_return == returns.max()


def test_evaluator_replaces_a_nan_first_evaluation_with_the_first_number(monkeypatch):
    # a diverged first evaluation (NaN returns) is best only until a number arrives, as in BestSnapshot
    import irl_course.deep.pg_common as pg

    evaluator = Evaluator(None, "CartPole-v1", 1, 2, eval_seed=10_000, snapshot=lambda: "snapshot")
    real = pg.evaluate_policy
    monkeypatch.setattr(pg, "evaluate_policy", lambda *a, **k: np.array([np.nan, np.nan]))
    evaluator.maybe(1, push_left)
    monkeypatch.setattr(pg, "evaluate_policy", real)
    evaluator.maybe(2, push_left)
    assert evaluator.best_step == 2 and np.isfinite(evaluator.best_return)


def test_frozen_policy_does_not_follow_further_training():
    import gymnasium as gym

    env = gym.make("CartPole-v1")
    actor = make_policy(env.observation_space, env.action_space, (8,))
    obs = np.random.default_rng(0).normal(size=(64, 4)).astype(np.float32)
    frozen = frozen_policy(actor, None, torch.device("cpu"))
    before = frozen(obs)
    with torch.no_grad():
        for p in actor.parameters():
            p.mul_(-3.0)
    assert np.array_equal(frozen(obs), before)


def test_heldout_seeds_are_not_training_evaluation_seeds():
    assert HELDOUT_SEED >= EVAL_SEEDS_FROM + 100_000  # far beyond seed + 10_000 + i and GAIL's seed + 50_000 + i
    # evaluate_policy's default seed is the held-out one
    np.testing.assert_array_equal(evaluate_policy(balance, "CartPole-v1", 3, return_episode_returns=True),
                                  evaluate_policy(balance, "CartPole-v1", 3, HELDOUT_SEED, return_episode_returns=True))


RUNS = {
    "ppo": lambda: (ppo("CartPole-v1", total_steps=3072, seed=1, eval_every=512, eval_episodes=3, progress=False),
                    1 + 10_000),
    "trpo": lambda: (trpo("CartPole-v1", total_steps=2048, seed=0, n_steps=256, eval_every=512, eval_episodes=3,
                          progress=False), 10_000),
    "vpg": lambda: (vpg("CartPole-v1", total_steps=2048, seed=0, n_envs=4, n_steps=128, eval_every=512,
                        eval_episodes=3, progress=False), 10_000),
    "gail": lambda: (gail("CartPole-v1", first_episodes(load_expert("cartpole"), 2), total_steps=2048, seed=2,
                          n_envs=2, n_steps=256, eval_every=512, eval_episodes=3, progress=False),
                     2 + EVAL_SEEDS_FROM),
}


@pytest.mark.parametrize("name", list(RUNS))
def test_best_policy_is_the_policy_of_the_best_evaluation(name):
    result, eval_seed = RUNS[name]()
    h = result.history
    assert h["eval_returns"].shape == (len(h["eval_steps"]), 3)   # (evaluations, episodes), as in every trainer
    returns, steps = h["eval_mean"], h["eval_steps"]
    assert len(returns) >= 4 and result.best_policy is not None
    best = len(returns) - 1 - int(np.argmax(returns[::-1]))  # the last of the highest (a tie keeps the later)
    assert float(h["best_eval_return"]) == returns.max() and int(h["best_eval_step"]) == steps[best]
    # replaying the training evaluation gives back the recorded numbers: best_policy is that evaluation's policy
    def replay(policy):
        return evaluate_policy(policy, "CartPole-v1", 3, eval_seed)[0]
    assert replay(result.best_policy) == returns.max()
    assert replay(result.policy) == returns[-1]
    obs = np.random.default_rng(0).normal(size=(256, 4)).astype(np.float32)
    if best == len(returns) - 1:  # the last evaluation was the best: the same weights
        assert np.array_equal(result.best_policy(obs), result.policy(obs))
    elif returns[best] > returns[-1]:   # an earlier, strictly better one: a snapshot, not the live network
        assert not np.array_equal(result.best_policy(obs), result.policy(obs))


def test_no_evaluations_no_best_policy():
    result = ppo("CartPole-v1", total_steps=256, n_envs=2, n_steps=128, progress=False)
    assert result.best_policy is None
    assert result.history["best_eval_step"] is None and np.isnan(result.history["best_eval_return"])


def test_gails_old_trpo_batch_size_keyword_still_means_the_value_fit():
    import pytest

    from irl_course.irl.gail import policy_settings

    with pytest.warns(DeprecationWarning, match="vf_batch_size"):
        old = policy_settings("trpo", batch_size=32)
    assert old == policy_settings("trpo", vf_batch_size=32)


def test_batched_evaluation_plays_the_same_episodes_as_one_by_one():
    """Evaluator(batched=True) steps its episodes side by side (one forward pass per step for all of them);
    the returns are those of evaluate_policy() on the same seeds, episode by episode, for a trained PPO policy."""
    result = ppo("CartPole-v1", total_steps=2_048, seed=3, n_envs=4, n_steps=128, eval_every=0, progress=False)
    one_by_one = Evaluator(None, "CartPole-v1", 1, 6, eval_seed=10_003)
    batched = Evaluator(None, "CartPole-v1", 1, 6, eval_seed=10_003, batched=True)
    assert len(batched.envs) == 6 and len(one_by_one.envs) == 1
    one_by_one.maybe(1, result.policy), batched.maybe(1, result.policy)
    expected = evaluate_policy(result.policy, "CartPole-v1", 6, 10_003, return_episode_returns=True)
    np.testing.assert_array_equal(batched.returns[0], expected)
    np.testing.assert_array_equal(one_by_one.returns[0], expected)
    assert len(set(expected)) > 1          # the episodes differ, so an order mix-up would show

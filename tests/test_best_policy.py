"""Issue 20: DQN, DDPG, TD3 and SAC keep the best policy of their periodic evaluation, and a held-out judge.

These runs are tiny and do not need to learn: they check bookkeeping that holds for any run. The best
snapshot must be (a) the network of the evaluation with the highest mean return, so replaying it on those
evaluation seeds reproduces that mean exactly, and (b) a copy, so changing the live network later leaves it
alone.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from irl_course.deep.ddpg import ddpg
from irl_course.deep.dqn import dqn, greedy_returns
from irl_course.deep.off_policy import EVAL_SEED, HELDOUT_SEED, BestSnapshot, eval_env_copies, play_episodes
from irl_course.deep.sac import sac
from irl_course.deep.td3 import td3
from irl_course.utils.envs import evaluate_policy, make_env


@pytest.fixture(autouse=True)
def one_thread():
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


TINY_DQN = dict(total_steps=1_500, hidden=(32, 32), learning_starts=200, train_freq=4, gradient_steps=2,
                batch_size=32, eval_every=250, eval_episodes=3, progress=False, device="cpu")
TINY_AC = dict(total_steps=800, learning_starts=200, batch_size=32, eval_every=200, eval_episodes=2,
               progress=False, device="cpu")


def perturb(module: torch.nn.Module) -> None:
    """Stand-in for more training: move every weight of the live network."""
    with torch.no_grad():
        for p in module.parameters():
            p.add_(torch.randn_like(p))


def last_argmax(values) -> int:
    """The index of the last of the highest values: the evaluation a tie leaves best (BestSnapshot)."""
    values = np.asarray(values)
    return len(values) - 1 - int(np.argmax(values[::-1]))


# -- the snapshot itself --------------------------------------------------------------------------------
def test_best_snapshot_keeps_the_last_maximum_as_a_frozen_copy():
    net = torch.nn.Linear(2, 1)
    best = BestSnapshot()
    assert best.offer(0, -5.0, net) and best.step == 0
    assert best.offer(1, 3.0, net) and best.step == 1
    assert best.offer(2, 3.0, net) and best.step == 2               # a tie keeps the later one (a capped return)
    assert not best.offer(3, 2.0, net) and best.mean == 3.0 and best.step == 2
    kept = best.module.weight.detach().clone()
    perturb(net)
    torch.testing.assert_close(best.module.weight, kept)
    assert not best.module.training and not any(p.requires_grad for p in best.module.parameters())


def test_best_snapshot_is_not_stuck_on_a_first_nan_evaluation():
    """A diverged first evaluation (NaN) must not stay "best" for ever: NaN > x is False for every x."""
    net = torch.nn.Linear(2, 1)
    best = BestSnapshot()
    assert best.offer(0, float("nan"), net) and best.step == 0       # nothing better was offered yet
    assert best.offer(1, -500.0, net) and (best.step, best.mean) == (1, -500.0)
    assert not best.offer(2, float("nan"), net) and best.step == 1   # a NaN never replaces a number
    assert best.offer(3, -100.0, net) and best.step == 3
    later = BestSnapshot()
    assert later.offer(0, np.nan, net) and not later.offer(1, np.nan, net) and later.step == 0


# -- DQN ------------------------------------------------------------------------------------------------
def test_dqn_best_policy_is_the_snapshot_of_its_best_evaluation():
    seed = 3
    result = dqn("CartPole-v1", seed=seed, **TINY_DQN)
    h = result.history
    means = h.eval_returns.mean(axis=1)
    assert h.best_eval_mean == means.max()
    assert h.best_eval_step == h.eval_steps[last_argmax(means)]
    # replaying the snapshot on the training evaluation's seeds reproduces the best mean exactly
    envs = [make_env("CartPole-v1") for _ in range(TINY_DQN["eval_episodes"])]
    assert greedy_returns(result.best_q_network, envs, seed=seed + EVAL_SEED).mean() == h.best_eval_mean

    obs = np.random.default_rng(0).normal(size=(256, 4)).astype(np.float32)
    x = torch.from_numpy(obs)
    with torch.no_grad():
        best_q, last_q = result.best_q_network(x), result.q_network(x)
    best_actions = result.best_policy(obs)
    perturb(result.q_network)                                         # "more training" of the live network
    with torch.no_grad():
        torch.testing.assert_close(result.best_q_network(x), best_q, rtol=0, atol=0)
        assert not torch.allclose(result.q_network(x), last_q)       # the live network did change
    np.testing.assert_array_equal(result.best_policy(obs), best_actions)
    assert all(a.data_ptr() != b.data_ptr()
               for a, b in zip(result.best_q_network.parameters(), result.q_network.parameters()))


def test_dqn_without_evaluations_has_no_best_policy():
    result = dqn("CartPole-v1", seed=0, **{**TINY_DQN, "eval_every": None, "total_steps": 300})
    assert result.best_policy is None and result.best_q_network is None
    assert result.history.best_eval_step is None and np.isnan(result.history.best_eval_mean)


# -- DDPG, TD3, SAC -------------------------------------------------------------------------------------
@pytest.mark.parametrize("train, kwargs", [(ddpg, dict(actor_hidden=(32, 32), critic_hidden=(32, 32))),
                                           (td3, dict(hidden=(32, 32))), (sac, dict(hidden=(32, 32)))],
                         ids=["ddpg", "td3", "sac"])
def test_actor_critic_best_policy_is_the_snapshot_of_its_best_evaluation(train, kwargs):
    result = train("Pendulum-v1", seed=1, **TINY_AC, **kwargs)
    h = result.history
    assert h.best_eval_mean == h.eval_mean.max()
    assert h.best_eval_step == h.eval_steps[last_argmax(h.eval_mean)]
    replay, _ = play_episodes(result.best_actor, eval_env_copies(make_env("Pendulum-v1"), TINY_AC["eval_episodes"]),
                              seed=1 + EVAL_SEED)   # the run's seed + EVAL_SEED: the one rule
    assert replay.mean() == pytest.approx(h.best_eval_mean, rel=1e-12, abs=1e-9)

    obs = np.random.default_rng(0).normal(size=(64, 3)).astype(np.float32)
    best_actions = result.best_policy(obs)
    perturb(result.actor)
    np.testing.assert_array_equal(result.best_policy(obs), best_actions)
    assert not np.array_equal(result.policy(obs), best_actions)      # the live policy did change


def test_actor_critic_without_evaluations_has_no_best_policy():
    result = ddpg("Pendulum-v1", seed=0, **{**TINY_AC, "eval_every": 0, "total_steps": 300},
                  actor_hidden=(16,), critic_hidden=(16,))
    assert result.best_policy is None and result.best_actor is None and result.history.best_eval_step is None


# -- the held-out judge ---------------------------------------------------------------------------------
def test_heldout_episodes_start_where_no_training_evaluation_does():
    starts = []

    def first_obs_policy(obs):
        starts.append(np.asarray(obs).copy())
        return 0

    evaluate_policy(first_obs_policy, "CartPole-v1", 3, max_steps=1)     # the default seed: HELDOUT_SEED
    env = make_env("CartPole-v1")
    for i, start in enumerate(starts):
        np.testing.assert_array_equal(start, env.reset(seed=HELDOUT_SEED + i)[0])
        assert not np.array_equal(start, env.reset(seed=EVAL_SEED + i)[0])
    assert HELDOUT_SEED >= 100 * EVAL_SEED    # room for DQN's seed + EVAL_SEED + i with any test/benchmark seed


# -- evaluation on means a best policy, whatever the budget ----------------------------------------------
def _eval_on_but_rarely(name):
    """Each trainer with evaluations every 10_000 env steps but a budget of a few hundred."""
    from irl_course.deep.ppo import ppo
    from irl_course.deep.trpo import trpo
    from irl_course.deep.vpg import vpg

    pg = dict(total_steps=256, n_envs=2, n_steps=64, hidden=(8,), eval_every=10_000, eval_episodes=1, progress=False,
              device="cpu")
    ac = {**TINY_AC, "total_steps": 300, "eval_every": 10_000, "eval_episodes": 1}
    return {
        "dqn": lambda: dqn("CartPole-v1", seed=0, **{**TINY_DQN, "total_steps": 400, "eval_every": 10_000}),
        "vpg": lambda: vpg("CartPole-v1", **pg),
        "trpo": lambda: trpo("CartPole-v1", **pg),
        "ppo": lambda: ppo("CartPole-v1", **pg),
        "ddpg": lambda: ddpg("Pendulum-v1", actor_hidden=(8,), critic_hidden=(8,), **ac),
        "td3": lambda: td3("Pendulum-v1", hidden=(8,), **ac),
        "sac": lambda: sac("Pendulum-v1", hidden=(8,), **ac),
    }[name]()


@pytest.mark.parametrize("name", ["dqn", "vpg", "trpo", "ppo", "ddpg", "td3", "sac"])
def test_every_trainer_with_evaluations_has_a_best_policy(name):
    # the final policy is always evaluated, so a run with evaluations on keeps a best policy even when
    # eval_every exceeds its budget
    result = _eval_on_but_rarely(name)
    h = result.history
    assert len(h.eval_steps) == 1 and h.best_eval_step == h.eval_steps[-1]
    assert result.best_policy is not None


def test_dqn_evaluates_its_final_network_too():
    result = dqn("CartPole-v1", seed=0, **{**TINY_DQN, "total_steps": 600})    # eval_every=250
    assert result.history.eval_steps.tolist() == [250, 500, 600]

"""One history type and one training-evaluation seed rule for every trainer (issue 18).

Every deep-RL and GAIL trainer returns ``result.history`` as a :class:`TrainingHistory` with the same
common fields, and resets training-evaluation episode i with ``training_eval_seed(seed, eval_seed) + i``.
Replaying that episode set with the returned policy gives back the recorded evaluation, for each trainer.
"""

import numpy as np
import pytest
import torch

from irl_course.deep.ddpg import ddpg
from irl_course.deep.dqn import dqn
from irl_course.deep.ppo import ppo
from irl_course.deep.sac import sac
from irl_course.deep.td3 import td3
from irl_course.deep.trpo import trpo
from irl_course.deep.vpg import vpg
from irl_course.irl.bc import first_episodes
from irl_course.irl.experts import load_expert
from irl_course.irl.gail import EVAL_SEEDS_FROM, gail
from irl_course.utils.envs import EVAL_SEED, evaluate_policy, training_eval_seed
from irl_course.utils.history import TrainingHistory


@pytest.fixture(autouse=True)
def one_torch_thread():      # networks this small run many times faster on one thread than on two busy cores
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


CARTPOLE = dict(total_steps=1024, eval_every=512, eval_episodes=2, progress=False)
PENDULUM = dict(total_steps=400, eval_every=200, eval_episodes=2, learning_starts=100, batch_size=32,
                progress=False)
TRAINERS = {
    "dqn": (lambda **kw: dqn("CartPole-v1", learning_starts=500, hidden=(16,), **CARTPOLE, **kw), "CartPole-v1", 0),
    "vpg": (lambda **kw: vpg("CartPole-v1", n_envs=2, n_steps=128, **CARTPOLE, **kw), "CartPole-v1", 0),
    "ppo": (lambda **kw: ppo("CartPole-v1", n_envs=2, n_steps=128, **CARTPOLE, **kw), "CartPole-v1", 0),
    "trpo": (lambda **kw: trpo("CartPole-v1", n_envs=2, n_steps=128, **CARTPOLE, **kw), "CartPole-v1", 0),
    "gail": (lambda **kw: gail("CartPole-v1", first_episodes(load_expert("cartpole"), 1), n_envs=2, n_steps=128,
                               **CARTPOLE, **kw), "CartPole-v1", EVAL_SEEDS_FROM - EVAL_SEED),
    "ddpg": (lambda **kw: ddpg("Pendulum-v1", actor_hidden=(16,), critic_hidden=(16,), **PENDULUM, **kw),
             "Pendulum-v1", 0),
    "td3": (lambda **kw: td3("Pendulum-v1", hidden=(16,), **PENDULUM, **kw), "Pendulum-v1", 0),
    "sac": (lambda **kw: sac("Pendulum-v1", hidden=(16,), **PENDULUM, **kw), "Pendulum-v1", 0),
}


@pytest.mark.parametrize("name", list(TRAINERS))
def test_every_trainer_records_the_same_history_on_seeds_of_the_one_rule(name):
    train, env_id, extra = TRAINERS[name]
    seed = 3
    result = train(seed=seed)
    h = result.history
    assert isinstance(h, TrainingHistory)
    assert h.eval_steps.tolist() == ([512, 1024] if env_id == "CartPole-v1" else [200, 400])
    assert h.eval_returns.shape == (2, 2) and h.eval_mean.shape == (2,)
    assert h["eval_mean"] is not None and np.array_equal(h["eval_mean"], h.eval_mean)
    assert h.episode_steps.shape == h.episode_returns.shape
    assert h.best_eval_step in h.eval_steps.tolist() and h.best_eval_mean == h.eval_mean.max()
    assert h.best_eval_return == h.best_eval_mean
    # the final policy replayed on episodes seed + EVAL_SEED + i (GAIL: + 50_000) gives the last evaluation
    first = seed + EVAL_SEED + extra
    replay = evaluate_policy(result.policy, env_id, 2, first, return_episode_returns=True)
    np.testing.assert_allclose(replay, h.eval_returns[-1], rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("name", ["ppo", "ddpg", "dqn"])
def test_eval_seed_puts_several_runs_on_the_same_starts(name):
    train, env_id, _ = TRAINERS[name]
    result = train(seed=5, eval_seed=777)
    replay = evaluate_policy(result.policy, env_id, 2, 777, return_episode_returns=True)
    np.testing.assert_allclose(replay, result.history.eval_returns[-1], rtol=1e-6, atol=1e-6)


def test_training_eval_seed_rule():
    assert training_eval_seed(4) == 4 + EVAL_SEED
    assert training_eval_seed(4, 99) == 99
    assert training_eval_seed(4, base=EVAL_SEEDS_FROM) == 4 + EVAL_SEEDS_FROM


def test_history_reads_like_a_dict_and_says_what_it_has():
    h = TrainingHistory([5, 9], [1.0, 2.0], [10], [[3.0, 5.0]], best_eval_step=10, best_eval_mean=4.0,
                        logs={"losses": np.array([0.5])})
    assert h["losses"].tolist() == [0.5] and h["eval_mean"].tolist() == [4.0] and h["eval_std"].tolist() == [1.0]
    assert "losses" in h and "eval_steps" in h and "nothing" not in h and h.get("nothing", 7) == 7
    assert h.first_step_reaching(4.0) == 10 and h.first_step_reaching(4.5) is None
    with pytest.raises(KeyError, match="losses"):      # the message lists what there is
        h["policy_loss"]
    assert list(h) == h.keys() and "losses" in list(h)
    assert np.isnan(TrainingHistory([], [], [10], np.zeros((1, 0))).eval_mean).all()   # no episodes: no mean
    empty = TrainingHistory([], [], [], [])
    assert empty.eval_returns.shape == (0, 0) and empty.best_eval_step is None and np.isnan(empty.best_eval_mean)


def test_history_refuses_mismatched_or_clashing_records():
    with pytest.raises(ValueError, match="one entry per training episode"):
        TrainingHistory([1, 2], [1.0], [], [])
    with pytest.raises(ValueError, match="evaluations, episodes"):
        TrainingHistory([], [], [10, 20], [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="common fields"):
        TrainingHistory([], [], [], [], logs={"eval_steps": np.zeros(1)})

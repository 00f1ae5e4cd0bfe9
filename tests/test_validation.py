"""Issue 21: every public entry point refuses a bad hyper-parameter with a ValueError naming it."""

import numpy as np
import pytest

from irl_course.deep.ddpg import ddpg
from irl_course.deep.dqn import dqn
from irl_course.deep.ppo import ppo
from irl_course.deep.sac import sac
from irl_course.deep.td3 import td3
from irl_course.deep.trpo import trpo
from irl_course.deep.vpg import vpg
from irl_course.irl.apprenticeship import apprenticeship
from irl_course.irl.bc import behaviour_cloning
from irl_course.irl.gail import gail
from irl_course.irl.lp_irl import lp_irl_finite, lp_irl_sampled
from irl_course.irl.maxent import maxent_irl
from irl_course.tabular.mdp import FiniteMDP, gridworld
from irl_course.utils.validation import (
    check_distribution,
    check_gamma,
    check_nonneg,
    check_nonneg_int,
    check_positive,
    check_positive_int,
    check_probability,
)


def test_helpers_name_the_parameter_and_refuse_the_wrong_type():
    for bad in ("100", 2.5, 1e4, True, None, -1, 0):
        with pytest.raises(ValueError, match="total_steps must be an integer >= 1"):
            check_positive_int(total_steps=bad)
    check_positive_int(total_steps=100, n=np.int64(3))
    check_nonneg_int(learning_starts=0)
    with pytest.raises(ValueError, match="learning_starts"):
        check_nonneg_int(learning_starts=-1)
    for bad in (0, -1e-3, float("nan"), float("inf"), "1e-3", True):
        with pytest.raises(ValueError, match="lr must be a finite number"):
            check_positive(lr=bad)
    check_positive(lr=np.float32(1e-3))
    check_nonneg(l2=0.0)
    with pytest.raises(ValueError, match="l2"):
        check_nonneg(l2=-1)
    for bad in (1.01, -0.1, float("nan")):
        with pytest.raises(ValueError, match="gamma"):
            check_gamma(bad)
        with pytest.raises(ValueError, match="tau"):
            check_probability(tau=bad)
    assert check_gamma(1) == 1.0
    with pytest.raises(ValueError, match="initial contains NaN"):
        check_distribution("initial", [np.nan, 1.0], 2)


BAD_DEEP = [
    (sac, dict(gamma=1.5), "gamma"), (sac, dict(batch_size=0), "batch_size"), (sac, dict(total_steps="100"), "total_steps"),
    (sac, dict(total_steps=2.5), "total_steps"), (sac, dict(tau=2.0), "tau"), (sac, dict(lr=-1.0), "lr"),
    (ddpg, dict(gamma=1.5), "gamma"), (ddpg, dict(batch_size=0), "batch_size"), (ddpg, dict(noise_sigma=-1), "noise_sigma"),
    (td3, dict(gamma=1.01), "gamma"), (td3, dict(policy_delay=0), "policy_delay"),
    (sac, dict(log_every=0), "log_every"), (ddpg, dict(eval_episodes=0), "eval_episodes"),
    (ppo, dict(gamma=1.5), "gamma"), (ppo, dict(gae_lambda=2.0), "gae_lambda"), (ppo, dict(n_epochs=1.5), "n_epochs"),
    (trpo, dict(gamma=-0.1), "gamma"), (trpo, dict(cg_iters=0), "cg_iters"),
    (vpg, dict(gamma=1.5), "gamma"), (vpg, dict(total_steps="100"), "total_steps"),
]


@pytest.mark.parametrize("algorithm, bad, named", BAD_DEEP, ids=lambda x: getattr(x, "__name__", str(x)))
def test_deep_entry_points_name_the_bad_parameter(algorithm, bad, named):
    kwargs = dict(total_steps=64, progress=False) | bad
    with pytest.raises(ValueError, match=named):
        algorithm("Pendulum-v1", **kwargs)


@pytest.mark.parametrize("bad, named", [(dict(gamma=1.5), "gamma"), (dict(total_steps=2.5), "total_steps"),
                                        (dict(learning_rate=0.0), "learning_rate"), (dict(tau=1.5), "tau")])
def test_dqn_uses_the_shared_rule(bad, named):
    kwargs = dict(total_steps=64, progress=False) | bad
    with pytest.raises(ValueError, match=named):
        dqn("CartPole-v1", **kwargs)


def test_imitation_and_irl_entry_points_name_the_bad_parameter():
    with pytest.raises(ValueError, match="gamma"):
        gail("CartPole-v1", None, total_steps=64, gamma=1.5, progress=False)
    with pytest.raises(ValueError, match="batch_size"):
        gail("CartPole-v1", None, total_steps=64, batch_size=0, progress=False)
    with pytest.raises(ValueError, match="epochs"):
        behaviour_cloning(None, "CartPole-v1", epochs=0)
    with pytest.raises(ValueError, match="lr"):
        behaviour_cloning(None, "CartPole-v1", lr=float("nan"))
    mdp = gridworld(3, 3, gamma=0.9, sparse=False)
    with pytest.raises(ValueError, match="l2"):
        maxent_irl(mdp, np.eye(9), np.full(9, 1.0), horizon=9, l2=-1)
    with pytest.raises(ValueError, match="iterations"):
        maxent_irl(mdp, np.eye(9), np.full(9, 1.0), horizon=9, iterations="200")
    with pytest.raises(ValueError, match="l1_penalty"):
        lp_irl_finite(mdp, np.zeros(9, dtype=int), l1_penalty=-1)
    with pytest.raises(ValueError, match="gamma"):
        lp_irl_sampled(None, None, np.ones(2), solver=lambda w: None, evaluate=lambda p: np.ones(2), gamma=2.0)
    with pytest.raises(ValueError, match="iterations"):
        lp_irl_sampled(None, None, np.ones(2), solver=lambda w: None, evaluate=lambda p: np.ones(2), iterations=2.5)
    with pytest.raises(ValueError, match="gamma"):
        apprenticeship(None, None, np.ones(2), solver=lambda w: None, evaluate=lambda p: np.ones(2), gamma=1.5)
    with pytest.raises(ValueError, match="iterations"):
        apprenticeship(None, None, np.ones(2), solver=lambda w: None, evaluate=lambda p: np.ones(2), iterations=0)


def test_finite_mdp_refuses_a_nan_start_distribution():
    P = np.array([[[0.5, 0.5]], [[0.5, 0.5]]])
    with pytest.raises(ValueError, match="initial contains NaN"):
        FiniteMDP(P, np.zeros((2, 1)), 0.9, initial=[np.nan, 1.0])
    with pytest.raises(ValueError, match="gamma"):
        FiniteMDP(P, np.zeros((2, 1)), 1.5)

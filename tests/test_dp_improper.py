"""Issue 21: at gamma = 1 an improper policy is detected from the model, not from a singular solve."""

import numpy as np
import pytest
import scipy.sparse as sp

from irl_course.tabular.dp import policy_evaluation, policy_iteration, states_that_never_terminate, value_iteration
from irl_course.tabular.mdp import FiniteMDP, gridworld


def test_near_singular_chain_without_terminal_states_is_refused():
    # before the fix: V = +-1e15, no error (I - P_pi is only near-singular in floating point)
    mdp = FiniteMDP(P=[[[.1, .9]], [[.7, .3]]], R=[[1], [0]], gamma=1)
    with pytest.raises(ValueError, match="improper.*2 of 2 states"):
        policy_evaluation(mdp, np.array([0, 0]))
    with pytest.raises(ValueError, match="improper"):
        policy_iteration(mdp)


def test_one_state_that_cannot_terminate_is_named():
    # state 2 loops on itself; 0 -> 1 -> terminal 3
    P = np.zeros((4, 1, 4))
    P[0, 0, 1] = P[1, 0, 3] = P[2, 0, 2] = P[3, 0, 3] = 1.0
    mdp = FiniteMDP(P, -np.ones((4, 1)), 1.0, terminal=[0, 0, 0, 1])
    assert states_that_never_terminate(mdp.P_flat, mdp.terminal).tolist() == [False, False, True, False]
    with pytest.raises(ValueError, match=r"1 of 4 states \(e.g. state 2\)"):
        policy_evaluation(mdp, np.zeros(4, dtype=int))
    mdp_discounted = FiniteMDP(P, -np.ones((4, 1)), 0.9, terminal=[0, 0, 0, 1])
    assert np.isfinite(policy_evaluation(mdp_discounted, np.zeros(4, dtype=int))).all()


@pytest.mark.parametrize("sparse", [False, True])
def test_proper_policies_still_evaluate(sparse):
    mdp = gridworld(4, 5, gamma=1.0, sparse=sparse)
    V, pi = value_iteration(mdp)
    np.testing.assert_allclose(policy_evaluation(mdp, pi), V)
    np.testing.assert_allclose(policy_iteration(mdp, policy=pi)[0], V)
    assert not states_that_never_terminate(sp.csr_array(mdp.P_flat)[np.arange(20) * mdp.n_actions + pi],
                                           mdp.terminal).any()


@pytest.mark.parametrize("bad", [dict(max_iter=0), dict(max_iter=2.5), dict(tol=0.0), dict(tol=float("nan"))])
def test_dp_budgets_are_validated(bad):
    # value_iteration(max_iter=0) ended in an UnboundLocalError before issue 21
    mdp = gridworld(3, 3, gamma=0.9, sparse=False)
    name = next(iter(bad))
    with pytest.raises(ValueError, match=name):
        value_iteration(mdp, **bad)
    with pytest.raises(ValueError, match=name):
        policy_evaluation(mdp, np.zeros(9, dtype=int), method="iterative", **bad)
    if name == "max_iter":
        with pytest.raises(ValueError, match=name):
            policy_iteration(mdp, **bad)

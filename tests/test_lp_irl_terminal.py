"""LP IRL on MDPs with terminal states: the LP must count a terminal reward once, as the rest of the package does.

The package's convention (``occupancy``, ``linear_reward_mdp``, ``policy_evaluation``): a state reward r(s) is
collected in every state visited, a terminal one once, so V^pi = r + gamma K P_pi V^pi with K = diag(not terminal).
The checks below use only the package's own dynamic programming on ``linear_reward_mdp``, never the LP's algebra.
"""

import numpy as np
import pytest

from irl_course.irl.features import linear_reward_mdp
from irl_course.irl.lp_irl import constraint_rows, lp_irl_finite
from irl_course.tabular import FiniteMDP, gridworld, value_iteration
from irl_course.tabular.dp import bellman_backup, policy_evaluation

TOL = 1e-6   # HiGHS meets its constraints to ~1e-7 on rewards bounded by 1; values scale with 1 / (1 - gamma)


def terminal_goal_gridworld():
    return gridworld(4, 4, gamma=0.9)


def cliff_walking():
    return FiniteMDP.from_gymnasium("CliffWalking-v1", gamma=0.99)


def frozen_lake():
    return FiniteMDP.from_gymnasium("FrozenLake-v1", gamma=0.95)


MDPS = {"gridworld 4x4": terminal_goal_gridworld, "CliffWalking": cliff_walking, "FrozenLake": frozen_lake}


def expert_q(mdp: FiniteMDP, reward: np.ndarray, pi: np.ndarray) -> np.ndarray:
    """Q^{pi}(s, a) (S, A) under the state reward ``reward``, by the package's policy evaluation."""
    m = linear_reward_mdp(mdp, np.eye(mdp.n_states), reward)
    return bellman_backup(m, policy_evaluation(m, pi))


@pytest.mark.parametrize("name", list(MDPS))
def test_mdp_has_terminal_states(name):
    assert MDPS[name]().terminal.any()


@pytest.mark.parametrize("name", list(MDPS))
def test_constraint_rows_are_q_differences_under_the_package_convention(name):
    """gamma D[s, a] . R = Q^{pi_E}(s, pi_E(s)) - Q^{pi_E}(s, a), with Q from policy_evaluation, for any R."""
    mdp = MDPS[name]()
    _, pi = value_iteration(mdp)
    R = np.random.default_rng(0).uniform(-1.0, 1.0, mdp.n_states)
    Q = expert_q(mdp, R, pi)
    live = ~mdp.terminal
    want = (Q[np.arange(mdp.n_states), pi][:, None] - Q)[live]
    got = mdp.gamma * np.einsum("sat,t->sa", constraint_rows(mdp, pi), R)[live]
    np.testing.assert_allclose(got, want, atol=1e-9, err_msg=f"{name}: LP advantages differ from policy_evaluation's")


@pytest.mark.parametrize("l1_penalty", [0.0, 1.05])
@pytest.mark.parametrize("name", list(MDPS))
def test_expert_is_optimal_under_the_recovered_reward(name, l1_penalty):
    """In every non-terminal state no action beats the expert's, and V^{pi_E} = V^* (value iteration)."""
    mdp = MDPS[name]()
    _, pi = value_iteration(mdp)
    R = lp_irl_finite(mdp, pi, l1_penalty=l1_penalty, r_max=1.0).reward
    Q = expert_q(mdp, R, pi)
    live = ~mdp.terminal
    advantage = (Q.max(axis=1) - Q[np.arange(mdp.n_states), pi])[live]
    bad = np.flatnonzero(live)[advantage > TOL]
    assert bad.size == 0, (f"{name}: the expert is not optimal under the recovered reward in states {bad.tolist()} "
                           f"(best action beats it by up to {advantage.max():.3g})")
    m = linear_reward_mdp(mdp, np.eye(mdp.n_states), R)
    V_star, _ = value_iteration(m, tol=1e-10)
    np.testing.assert_allclose(policy_evaluation(m, pi)[live], V_star[live], atol=1e-5)

"""Checks for exercises/01_mdps_and_gymnasium.ipynb.

The tiny MDP used below ("stay or go") is solved by hand in the exercise notebook:

* state 0, action 0 ("stay"): reward 1, stay in 0;   action 1 ("go"): reward 0, move to 1
* state 1, action 0 ("stay"): reward 2, stay in 1;   action 1 ("go"): reward 0, move to 0

With gamma = 0.9, staying in 1 forever is worth 2 / (1 - 0.9) = 20, so V*(1) = 20, and from 0 going
is worth 0 + 0.9 * 20 = 18 > 1 / (1 - 0.9) = 10, so V*(0) = 18 and pi* = [go, stay] = [1, 0].
"""

from __future__ import annotations

import numpy as np

from irl_course.checks import call, exercise, expect_array, expect_scalar, fail, passed


def stay_or_go(gamma: float = 0.9):
    """P (2, 2, 2), R (2, 2), gamma of the hand-solved MDP above."""
    P = np.zeros((2, 2, 2))
    P[0, 0, 0] = P[0, 1, 1] = P[1, 0, 1] = P[1, 1, 0] = 1.0
    R = np.array([[1.0, 0.0], [2.0, 0.0]])
    return P, R, gamma


def three_state_mdp():
    """A stochastic 3-state, 2-action MDP for Bellman backups (S != A, so broadcasting bugs show)."""
    P = np.array([
        [[0.5, 0.5, 0.0], [0.0, 0.0, 1.0]],
        [[1.0, 0.0, 0.0], [0.0, 0.2, 0.8]],
        [[0.0, 0.0, 1.0], [0.3, 0.3, 0.4]],
    ])
    R = np.array([[1.0, 0.0], [-1.0, 2.0], [0.0, 0.5]])
    return P, R


def _is_number(x) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, (bool, np.bool_))


def _uniform_policy_values(P, R, gamma) -> np.ndarray:
    """V of the uniformly random policy: what value iteration gives with a mean in place of the max."""
    n = R.shape[0]
    P_pi, R_pi = P.mean(axis=1), R.mean(axis=1)
    return np.linalg.solve(np.eye(n) - gamma * P_pi, R_pi)


@exercise("Exercise 1.1 (discounted return)")
def discounted_return(fn) -> None:
    """Exercise 1.1: ``fn(rewards, gamma)`` returns G_0 = sum_t gamma^t R_{t+1} (thesis Eq. 2.3-2.4)."""
    ex = "Exercise 1.1 (discounted return)"
    cases = [
        # (rewards, gamma, answer worked out by hand)
        ([1.0, 1.0, 1.0], 0.5, 1.0 + 0.5 + 0.25),
        ([0.0, 0.0, 10.0], 0.9, 0.81 * 10.0),
        ([5.0], 0.0, 5.0),
        ([-1.0, -1.0, -1.0, -1.0], 1.0, -4.0),
        ([2.0, 0.0, -4.0], 0.5, 2.0 - 1.0),
        ([], 0.9, 0.0),
    ]
    for rewards, gamma, answer in cases:
        got = call(ex, fn, list(rewards), gamma)
        what = f"discounted_return({rewards}, gamma={gamma})"
        if _is_number(got) and not np.isclose(float(got), answer) and np.isclose(float(got), sum(rewards)):
            fail(ex, f"{what}: expected {answer:.6g}, got {float(got):.6g}, the plain sum of the rewards: gamma is "
                     "forgotten. The reward R_(t+1) is discounted by gamma^t.")
        expect_scalar(ex, what, got, answer)
    passed(ex, len(cases))


@exercise("Exercise 1.2 (Bellman backup)")
def bellman_backup(fn) -> None:
    """Exercise 1.2: ``fn(P, R, gamma, V)`` returns Q(s, a) = R(s, a) + gamma sum_s' P(s'|s, a) V(s')."""
    ex = "Exercise 1.2 (Bellman backup)"
    P, R = three_state_mdp()
    V = np.array([1.0, 2.0, 3.0])
    # By hand, gamma = 0.5:
    #   Q(0,0) = 1 + 0.5 (0.5*1 + 0.5*2) = 1.75     Q(0,1) = 0 + 0.5 * 3 = 1.5
    #   Q(1,0) = -1 + 0.5 * 1 = -0.5                 Q(1,1) = 2 + 0.5 (0.2*2 + 0.8*3) = 3.4
    #   Q(2,0) = 0 + 0.5 * 3 = 1.5                   Q(2,1) = 0.5 + 0.5 (0.3 + 0.6 + 1.2) = 1.55
    expected = np.array([[1.75, 1.5], [-0.5, 3.4], [1.5, 1.55]])
    got = call(ex, fn, P.copy(), R.copy(), 0.5, V.copy())
    if isinstance(got, np.ndarray) and got.shape == expected.shape and np.allclose(got, R + P @ V):
        fail(ex, "Q for the 3-state MDP with gamma = 0.5: got R + sum_s' P V, gamma is forgotten. The next state's "
                 "value is discounted: Q(s, a) = R(s, a) + gamma * sum_s' P(s'|s, a) V(s')")
    expect_array(ex, "Q for the 3-state MDP with gamma = 0.5", got, expected)
    got = call(ex, fn, P.copy(), R.copy(), 0.0, V.copy())
    expect_array(ex, "Q with gamma = 0 (only the immediate reward counts)", got, R)
    Ps, Rs, _ = stay_or_go()
    got = call(ex, fn, Ps, Rs, 0.9, np.array([18.0, 20.0]))
    expect_array(ex, "Q for stay-or-go at V* = [18, 20]", got, np.array([[1 + 0.9 * 18, 0.9 * 20], [2 + 0.9 * 20, 0.9 * 18]]))
    passed(ex, 3)


@exercise("Exercise 1.3 (value iteration)")
def value_iteration(fn) -> None:
    """Exercise 1.3: ``fn(P, R, gamma, tol)`` returns (V*, greedy policy as an int array)."""
    ex = "Exercise 1.3 (value iteration)"
    P, R, gamma = stay_or_go(0.9)
    result = call(ex, fn, P.copy(), R.copy(), gamma, 1e-10)
    if not (isinstance(result, tuple) and len(result) == 2):
        fail(ex, f"value_iteration should return a pair (V, policy), got {type(result).__name__}")
    V, policy = result
    if isinstance(V, np.ndarray) and V.shape == (2,) and np.allclose(V, _uniform_policy_values(P, R, gamma), atol=1e-4):
        fail(ex, f"V of stay-or-go (gamma = 0.9): got {np.round(V, 4).tolist()}, the values of the policy that picks "
                 "actions uniformly at random: the backup takes the *mean* over actions. Value iteration takes the "
                 "max, V(s) = max_a Q(s, a), expected [18, 20]")
    expect_array(ex, "V* of stay-or-go (gamma = 0.9)", V, np.array([18.0, 20.0]), atol=1e-6)
    expect_array(ex, "the greedy policy of stay-or-go", policy, np.array([1, 0]), kind="i")

    V, policy = call(ex, fn, P.copy(), R.copy(), 0.0, 1e-10)
    expect_array(ex, "V* with gamma = 0 (myopic: the best immediate reward)", V, np.array([1.0, 2.0]), atol=1e-6)
    expect_array(ex, "the myopic policy (gamma = 0)", policy, np.array([0, 0]), kind="i")

    # A random stochastic MDP, checked against the library's value iteration.
    from irl_course.tabular import FiniteMDP
    from irl_course.tabular import value_iteration as reference

    rng = np.random.default_rng(0)
    P = rng.dirichlet(np.ones(6), size=(6, 3))
    R = rng.normal(size=(6, 3))
    V_ref, pi_ref = reference(FiniteMDP(P, R, 0.95), tol=1e-10)
    V, policy = call(ex, fn, P.copy(), R.copy(), 0.95, 1e-10)
    expect_array(ex, "V* of a random 6-state MDP (gamma = 0.95)", V, V_ref, atol=1e-5)
    expect_array(ex, "the greedy policy of a random 6-state MDP", policy, pi_ref, kind="i")
    passed(ex, 3)

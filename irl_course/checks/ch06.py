"""Checks for exercises/06_linear_irl.ipynb.

The hand-worked answers are in the comments; the larger cases compare with the library
(``irl_course.irl``), whose own tests pin it to hand-worked values and to the papers' results.
"""

from __future__ import annotations

import numpy as np

from irl_course.checks import call, exercise, expect_array, fail, passed


# -- Exercise 6.1 -------------------------------------------------------------------------------
@exercise("Exercise 6.1 (feature expectations)")
def feature_expectations(fn) -> None:
    """Exercise 6.1: ``fn(episodes, gamma)`` with ``episodes`` a list of (T_i + 1, k) feature arrays
    (phi(s_0) .. phi(s_T) of each episode) returns mu = mean over episodes of sum_t gamma^t phi(s_t)."""
    ex = "Exercise 6.1 (feature expectations)"
    e1 = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 1.0]])   # sum: [1, 0] + 0.5 [0, 1] + 0.25 [0, 1] = [1, 0.75]
    e2 = np.array([[0.0, 2.0]])                             # one state only: [0, 2]
    cases = [
        ([e1], 0.5, np.array([1.0, 0.75])),
        ([e1, e2], 0.5, np.array([0.5, 1.375])),            # mean of [1, 0.75] and [0, 2]
        ([e1], 1.0, np.array([1.0, 2.0])),                  # undiscounted: plain sums
        ([e1, e1[:2]], 0.0, np.array([1.0, 0.0])),          # gamma = 0: only s_0 counts
    ]
    for episodes, gamma, answer in cases:
        got = call(ex, fn, [e.copy() for e in episodes], gamma)
        lengths = [len(e) for e in episodes]
        what = f"feature_expectations({len(episodes)} episode(s) of lengths {lengths}, gamma={gamma})"
        if isinstance(got, np.ndarray) and got.shape == answer.shape and len(episodes) == 2 and \
                np.allclose(got, 2 * answer):
            fail(ex, f"{what}: got the sum over episodes {got}; Eq. 3.29 averages over the m episodes (divide by m)")
        expect_array(ex, what, got, answer)
    passed(ex, len(cases))


# -- Exercise 6.2 -------------------------------------------------------------------------------
def _chain():
    """3 states, 2 actions: action 0 stays, action 1 moves right (state 2 loops)."""
    P = np.zeros((3, 2, 3))
    P[[0, 1, 2], 0, [0, 1, 2]] = 1.0
    P[[0, 1, 2], 1, [1, 2, 2]] = 1.0
    return P


@exercise("Exercise 6.2 (LP IRL constraint rows)")
def lp_constraint_rows(fn) -> None:
    """Exercise 6.2: ``fn(P, gamma, expert_policy, s)`` returns the rows (A - 1, S)
    (P[s, pi(s)] - P[s, a]) (I - gamma P_pi)^{-1} for the actions a != pi(s), in increasing order of a."""
    from irl_course.irl.lp_irl import constraint_rows
    from irl_course.tabular import FiniteMDP

    ex = "Exercise 6.2 (LP IRL constraint rows)"
    P = _chain()
    pi = np.array([1, 1, 0])
    # By hand, gamma = 0.5: P_pi moves 0->1->2, 2 stays. (I - 0.5 P_pi)^{-1} row 1 = [0, 1, 1] (1 + 0.5 + 0.25 + ...
    # from 2's loop: 0.5/(1-0.5) = 1), row 2 = [0, 0, 2]. State 1: P[1, 1] - P[1, 0] = [0, -1, 1]
    # -> [0, -1, 1] @ inv = -[0, 1, 1] + [0, 0, 2] = [0, -1, 1].
    hand = np.array([[0.0, -1.0, 1.0]])
    got = call(ex, fn, P.copy(), 0.5, pi.copy(), 1)
    expect_array(ex, "lp_constraint_rows(chain, gamma=0.5, pi=[1, 1, 0], s=1)", got, hand)
    rng = np.random.default_rng(6)
    n = 1
    for S, A, gamma in ((4, 3, 0.9), (5, 4, 0.7)):
        P = rng.random((S, A, S))
        P /= P.sum(axis=2, keepdims=True)
        pi = rng.integers(A, size=S)
        D = constraint_rows(FiniteMDP(P, np.zeros((S, A)), gamma), pi)
        for s in range(S):
            answer = D[s][np.arange(A) != pi[s]]
            got = call(ex, fn, P.copy(), gamma, pi.copy(), s)
            what = f"lp_constraint_rows(random {S}-state, {A}-action MDP, gamma={gamma}, s={s})"
            if isinstance(got, np.ndarray) and got.shape == (A, S):
                fail(ex, f"{what} has shape {got.shape}: leave out the expert's own action (its row is all zeros)")
            if isinstance(got, np.ndarray) and got.shape == answer.shape and np.allclose(got, -answer):
                fail(ex, f"{what}: the sign is flipped; the expert's row comes first, P[s, pi(s)] - P[s, a]")
            expect_array(ex, what, got, answer, atol=1e-8)
            n += 1
    passed(ex, n)


# -- Exercise 6.3 -------------------------------------------------------------------------------
@exercise("Exercise 6.3 (projection step)")
def projection_step(fn) -> None:
    """Exercise 6.3: ``fn(mu_E, mu_bar, mu_new)`` returns the point of the segment [mu_bar, mu_new]
    nearest mu_E (Abbeel and Ng's projection step, clipped to the segment)."""
    ex = "Exercise 6.3 (projection step)"
    cases = [
        # mu_E above the middle of a horizontal segment: the foot of the perpendicular, [1, 0]
        ((1.0, 1.0), (0.0, 0.0), (2.0, 0.0), (1.0, 0.0)),
        # segment of length 4: alpha = (4 * 1) / 16 = 0.25 -> [1, 0]
        ((1.0, 3.0), (0.0, 0.0), (4.0, 0.0), (1.0, 0.0)),
        # beyond the end: alpha = 3 / 1 -> clipped to 1, the point mu_new = [1, 0]
        ((3.0, 1.0), (0.0, 0.0), (1.0, 0.0), (1.0, 0.0)),
        # behind the start: alpha < 0 -> clipped to 0, stays at mu_bar = [1, 1]
        ((0.0, 1.0), (1.0, 1.0), (2.0, 1.0), (1.0, 1.0)),
        # diagonal in 3-D: alpha = ((1,1,1).(1,2,0)) / 3 = 1 -> [1, 1, 1]
        ((1.0, 2.0, 0.0), (0.0, 0.0, 0.0), (1.0, 1.0, 1.0), (1.0, 1.0, 1.0)),
    ]
    for mu_E, mu_bar, mu_new, answer in cases:
        args = [np.array(v) for v in (mu_E, mu_bar, mu_new)]
        got = call(ex, fn, *args)
        expect_array(ex, f"projection_step(mu_E={list(mu_E)}, mu_bar={list(mu_bar)}, mu_new={list(mu_new)})",
                     got, np.array(answer))
    passed(ex, len(cases))


# -- Exercise 6.4 -------------------------------------------------------------------------------
@exercise("Exercise 6.4 (soft Bellman backup)")
def soft_bellman_backup(fn) -> None:
    """Exercise 6.4: ``fn(P, reward, V_next)`` returns (Q (S, A), V (S,)) of one soft Bellman backup:
    Q = reward[s] + sum_s' P[s, a, s'] V_next[s'], V = log sum_a exp Q."""
    ex = "Exercise 6.4 (soft Bellman backup)"
    P = _chain()
    # reward [0, 0, 1], V_next = [0, 0, 0]: Q = reward in every action; V = r + log 2
    cases = [(np.array([0.0, 0.0, 1.0]), np.zeros(3)),
             # V_next = [0, 1, 2]: state 0 stays (0) or moves to 1 (1): Q[0] = [0, 1], V[0] = log(1 + e)
             (np.zeros(3), np.array([0.0, 1.0, 2.0])),
             (np.array([1.0, -2.0, 0.5]), np.array([5.0, -1.0, 3.0]))]
    for reward, V_next in cases:
        Q_ans = reward[:, None] + P @ V_next
        V_ans = np.log(np.exp(Q_ans).sum(axis=1))
        got = call(ex, fn, P.copy(), reward.copy(), V_next.copy())
        what = f"soft_bellman_backup(chain, reward={reward.tolist()}, V_next={V_next.tolist()})"
        if not (isinstance(got, tuple) and len(got) == 2):
            fail(ex, f"{what} should return a pair (Q, V), got {type(got).__name__}")
        Q, V = got
        expect_array(ex, f"Q of {what}", Q, Q_ans)
        if isinstance(V, np.ndarray) and V.shape == V_ans.shape and np.allclose(V, Q_ans.max(axis=1)):
            fail(ex, f"V of {what} is max_a Q: the soft backup uses log sum_a exp Q(s, a) instead of the max")
        expect_array(ex, f"V of {what}", V, V_ans)
    passed(ex, len(cases))

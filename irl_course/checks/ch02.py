"""Checks for exercises/02_tabular_methods.ipynb.

Every expected answer below is worked out by hand in the comments next to it. The one statistical
check (Exercise 2.4) draws many actions from a generator with a fixed seed and compares the counts
with their expected values; its tolerances are about six binomial standard deviations, so a correct
answer fails with a probability below one in a hundred million, while the classic bugs miss by far more.
"""

from __future__ import annotations

import numbers

import numpy as np

from irl_course.checks import call, exercise, expect_array, expect_scalar, fail, passed


# -- Exercise 2.1 -------------------------------------------------------------------------------
@exercise("Exercise 2.1 (TD target)")
def td_target(fn) -> None:
    """Exercise 2.1: ``fn(reward, next_q_value, gamma, terminated)`` returns the one-step TD target:
    ``reward`` after a terminal transition, else ``reward + gamma * next_q_value`` (thesis Eq. 2.8)."""
    ex = "Exercise 2.1 (TD target)"
    cases = [
        # (reward, next_q_value, gamma, terminated, answer worked out by hand)
        (1.0, 5.0, 0.9, False, 1.0 + 0.9 * 5.0),       # = 5.5
        (-1.0, -3.0, 1.0, False, -1.0 - 3.0),           # = -4.0, no discounting
        (0.0, 2.0, 0.5, False, 0.0 + 0.5 * 2.0),        # = 1.0
        (2.0, -4.0, 0.0, False, 2.0),                   # gamma = 0: only the reward counts
        (1.0, 5.0, 0.9, True, 1.0),                     # terminal: no future, whatever next_q_value says
        (10.0, 100.0, 0.99, True, 10.0),
        (-1.0, 7.0, 1.0, np.True_, -1.0),               # NumPy's bool (from an array of flags) is a flag too
    ]
    for reward, next_q, gamma, terminated, answer in cases:
        got = call(ex, fn, reward, next_q, gamma, terminated)
        what = f"td_target(reward={reward}, next_q_value={next_q}, gamma={gamma}, terminated={bool(terminated)})"
        if terminated:
            _expect_terminal(ex, what, got, answer, bootstrapped=reward + gamma * next_q)
        elif gamma != 1.0 and isinstance(got, (int, float, np.integer, np.floating)) \
                and not isinstance(got, (bool, np.bool_)) and np.isclose(float(got), reward + next_q) \
                and not np.isclose(float(got), answer):
            fail(ex, f"{what}: expected {answer:.6g}, got {float(got):.6g} = reward + next_q_value: gamma is "
                     "forgotten. The next state's value is discounted: reward + gamma * next_q_value.")
        expect_scalar(ex, what, got, answer)
    passed(ex, len(cases))


def _expect_terminal(ex: str, what: str, got, answer: float, *, bootstrapped: float) -> None:
    """Name the classic mistake: bootstrapping from the state after a terminal transition."""
    if isinstance(got, (int, float, np.integer, np.floating)) and not isinstance(got, (bool, np.bool_)) \
            and np.isclose(float(got), bootstrapped) and not np.isclose(bootstrapped, answer):
        fail(ex, f"{what}: expected {answer:.6g}, got {float(got):.6g} = reward + gamma * next_q_value. After a "
                 "terminal transition there is no next state to bootstrap from: the target is just the reward.")


# -- Exercise 2.2 -------------------------------------------------------------------------------
def q_table() -> np.ndarray:
    """The 3-state, 4-action table every case of Exercise 2.2 starts from (S != A on purpose)."""
    return np.array([
        [0.0, 1.0, 2.0, 0.0],
        [4.0, -1.0, 3.0, 2.0],
        [0.0, 0.0, 0.0, 0.0],
    ])


@exercise("Exercise 2.2 (Q-learning update)")
def q_learning_update(fn) -> None:
    """Exercise 2.2: ``fn(q, s, a, r, s_next, terminated, alpha, gamma)`` applies one Q-learning
    update (thesis Eq. 2.10-2.11) to ``q[s, a]`` in place; every other entry stays as it was."""
    ex = "Exercise 2.2 (Q-learning update)"
    cases = [
        # (s, a, r, s_next, terminated, alpha, gamma, new q[s, a] worked out by hand from q_table())
        # max_a q[1, a] = 4: target = -1 + 0.9 * 4 = 2.6; q[0, 1] = 1 + 0.5 * (2.6 - 1) = 1.8
        (0, 1, -1.0, 1, False, 0.5, 0.9, 1.8),
        # terminal: target = 5 (no bootstrap); q[1, 2] = 3 + 0.1 * (5 - 3) = 3.2
        (1, 2, 5.0, 0, True, 0.1, 0.9, 3.2),
        # max_a q[0, a] = 2: target = 0 + 0.5 * 2 = 1; alpha = 1 replaces the old value: q[2, 0] = 1
        (2, 0, 0.0, 0, False, 1.0, 0.5, 1.0),
        # a self-loop, s_next = s: target = 1 + 0.9 * max(4, -1, 3, 2) = 4.6; q[1, 0] = 4 + 0.5 * 0.6 = 4.3
        (1, 0, 1.0, 1, False, 0.5, 0.9, 4.3),
        # alpha = 0 learns nothing: q[0, 3] stays 0
        (0, 3, 7.0, 1, False, 0.0, 0.9, 0.0),
    ]
    for s, a, r, s_next, terminated, alpha, gamma, answer in cases:
        q = q_table()
        what = f"q[{s}, {a}] after q_learning_update(q, s={s}, a={a}, r={r}, s_next={s_next}, " \
               f"terminated={terminated}, alpha={alpha}, gamma={gamma})"
        call(ex, fn, q, s, a, r, s_next, terminated, alpha, gamma)
        expected = q_table()
        expected[s, a] = answer
        if not isinstance(q, np.ndarray) or q.shape != expected.shape or q.dtype.kind != "f":
            fail(ex, f"q must stay a float array of shape {expected.shape}; it became {type(q).__name__} "
                     f"{getattr(q, 'shape', '')} {getattr(q, 'dtype', '')}")
        if np.array_equal(q, q_table()) and answer != q_table()[s, a]:
            fail(ex, f"{what}: q was not changed. Update the array you were given in place "
                     "(q[s, a] += ...), do not build a new one.")
        others = np.ones(expected.shape, dtype=bool)
        others[s, a] = False
        if not np.allclose(q[others], expected[others]):
            changed = [tuple(int(i) for i in ix) for ix in np.argwhere(~np.isclose(q, expected) & others)]
            fail(ex, f"{what}: only q[{s}, {a}] may change, but entries {changed} changed too")
        _diagnose_q_update(ex, what, float(q[s, a]), answer, s, a, r, s_next, terminated, alpha, gamma)
        expect_array(ex, f"q after q_learning_update(q, s={s}, a={a}, ...)", q, expected)
    passed(ex, len(cases))


def _diagnose_q_update(ex, what, got, answer, s, a, r, s_next, terminated, alpha, gamma) -> None:
    """Name the two classic mistakes when the learner's value is exactly what they would give."""
    q = q_table()
    if np.isclose(got, answer):
        return
    old = q[s, a]
    sarsa_like = old + alpha * (r + (0.0 if terminated else gamma * q[s_next, a]) - old)
    bootstrapped = old + alpha * (r + gamma * q[s_next].max() - old)
    mean_like = old + alpha * (r + (0.0 if terminated else gamma * q[s_next].mean()) - old)
    undiscounted = old + alpha * (r + (0.0 if terminated else q[s_next].max()) - old)
    if not terminated and np.isclose(got, mean_like) and not np.isclose(mean_like, answer):
        fail(ex, f"{what}: expected {answer:.6g}, got {got:.6g}, which uses the *mean* over a' of q[s_next, a']. "
                 "Q-learning bootstraps from the best next action: the max over a' (Eq. 2.10).")
    if not terminated and gamma != 1.0 and np.isclose(got, undiscounted) and not np.isclose(undiscounted, answer):
        fail(ex, f"{what}: expected {answer:.6g}, got {got:.6g}: gamma is forgotten. The target is "
                 "r + gamma * max_a' q[s_next, a'].")
    if terminated and np.isclose(got, bootstrapped):
        fail(ex, f"{what}: expected {answer:.6g}, got {got:.6g}, which bootstraps from the next state. After a "
                 "terminal transition the target is just r.")
    if not terminated and np.isclose(got, sarsa_like):
        fail(ex, f"{what}: expected {answer:.6g}, got {got:.6g}, which uses q[s_next, a]. Q-learning's target "
                 "uses the best next action, max over a' of q[s_next, a'] (Eq. 2.10).")


# -- Exercise 2.3 -------------------------------------------------------------------------------
@exercise("Exercise 2.3 (first-visit mask)")
def first_visit_mask(fn) -> None:
    """Exercise 2.3: ``fn(states, actions)`` returns a bool array, True at the first occurrence of
    each (state, action) pair in the episode (Algorithm 1, line 6)."""
    ex = "Exercise 2.3 (first-visit mask)"
    cases = [
        # (states, actions, expected mask worked out by hand)
        # pairs (0,1) (1,1) (0,1) (2,0) (0,0): the 3rd repeats the 1st; (0,0) is new although state 0 is not
        ([0, 1, 0, 2, 0], [1, 1, 1, 0, 0], [True, True, False, True, True]),
        # one pair three times: only the first counts
        ([3, 3, 3], [2, 2, 2], [True, False, False]),
        # pairs (2,0) (0,0) (2,1) (0,0): the last repeats the 2nd
        ([2, 0, 2, 0], [0, 0, 1, 0], [True, True, True, False]),
        # action index 5: an encoding such as s * 4 + a would make (0,5) and (1,1) collide
        ([0, 1, 0], [5, 1, 5], [True, True, False]),
        # no repeats at all: every step is a first visit
        ([0, 1, 2], [0, 0, 0], [True, True, True]),
        # an empty episode has an empty mask
        ([], [], []),
    ]
    for states, actions, answer in cases:
        s, a = np.array(states, dtype=int), np.array(actions, dtype=int)
        got = call(ex, fn, s.copy(), a.copy())
        what = f"first_visit_mask(states={states}, actions={actions})"
        expected = np.array(answer, dtype=bool)
        if not isinstance(got, np.ndarray):
            fail(ex, f"{what} should be a numpy bool array of shape {expected.shape}, but it is {type(got).__name__}")
        if got.shape != expected.shape:
            fail(ex, f"{what} should have shape {expected.shape} (one flag per step), but it has shape {got.shape}")
        if got.dtype != bool:
            fail(ex, f"{what} should have dtype bool (True/False per step), but its dtype is {got.dtype}")
        if np.array_equal(got, expected):
            continue
        if got.all():
            fail(ex, f"{what}: expected {expected.tolist()}, got every step marked {got.tolist()}. That is "
                     "every-visit Monte Carlo; first-visit counts a repeated (state, action) pair only once.")
        if np.array_equal(got, _first_state_only(s)):
            fail(ex, f"{what}: expected {expected.tolist()}, got {got.tolist()}, the first visit of each *state*. "
                     "Algorithm 1, line 6 asks about the pair (S_t, A_t): a new action in an old state is a first visit.")
        fail(ex, f"{what}: expected {expected.tolist()}, got {got.tolist()}")
    passed(ex, len(cases))


def _first_state_only(states: np.ndarray) -> np.ndarray:
    mask = np.zeros(states.size, dtype=bool)
    mask[np.unique(states, return_index=True)[1]] = True
    return mask


# -- Exercise 2.4 -------------------------------------------------------------------------------
N_DRAWS = 10_000


@exercise("Exercise 2.4 (epsilon-greedy with ties)")
def epsilon_greedy(fn) -> None:
    """Exercise 2.4: ``fn(q_row, epsilon, rng)`` returns an int action: with probability epsilon a
    uniformly random one, else a greedy one with ties broken uniformly at random."""
    ex = "Exercise 2.4 (epsilon-greedy with ties)"
    rng = np.random.default_rng(2024)

    # Type first: one draw must be an int action in range.
    action = call(ex, fn, np.array([0.0, 2.0, 1.0, -1.0]), 0.0, rng)
    if isinstance(action, (bool, np.bool_)) or not isinstance(action, (numbers.Integral, np.integer)):
        fail(ex, f"epsilon_greedy should return an int action index, but it returned {type(action).__name__} "
                 f"{action!r}. Wrap it in int(...).")

    cases = [
        # (q_row, epsilon, expected probability of each action, worked out by hand)
        # one best action (1) and epsilon = 0: always 1
        ([0.0, 2.0, 1.0, -1.0], 0.0, [0.0, 1.0, 0.0, 0.0]),
        # actions 1 and 2 tie for the best: each half of the time; np.argmax would always give 1
        ([1.0, 3.0, 3.0, 0.0], 0.0, [0.0, 0.5, 0.5, 0.0]),
        # three-way tie at 1, 3, 4, and a tie at the bottom that must not matter
        ([0.0, 5.0, 0.0, 5.0, 5.0], 0.0, [0.0, 1 / 3, 0.0, 1 / 3, 1 / 3]),
        # all equal (a fresh table): uniform
        ([0.0, 0.0, 0.0], 0.0, [1 / 3, 1 / 3, 1 / 3]),
        # epsilon = 1: uniform, whatever q says
        ([1.0, 3.0, 3.0, 0.0], 1.0, [0.25, 0.25, 0.25, 0.25]),
        # epsilon = 0.2, one best action: greedy 0.8 + 0.2 / 4 = 0.85, each other action 0.2 / 4 = 0.05
        ([0.0, 2.0, 1.0, -1.0], 0.2, [0.05, 0.85, 0.05, 0.05]),
    ]
    for q_row, epsilon, probs in cases:
        q_row, probs = np.array(q_row), np.array(probs)
        what = f"epsilon_greedy(q_row={q_row.tolist()}, epsilon={epsilon})"
        draws = [call(ex, fn, q_row.copy(), epsilon, rng) for _ in range(N_DRAWS)]
        bad = [d for d in draws if isinstance(d, (bool, np.bool_)) or not isinstance(d, (numbers.Integral, np.integer))
               or not 0 <= d < q_row.size]
        if bad:
            fail(ex, f"{what} returned {bad[0]!r}; an action must be an int in [0, {q_row.size - 1}]")
        freq = np.bincount(np.asarray(draws, dtype=int), minlength=q_row.size) / N_DRAWS
        # six binomial standard deviations, and never less than 0.5 % (so exact 0/1 cases have some slack)
        tol = np.maximum(6 * np.sqrt(probs * (1 - probs) / N_DRAWS), 0.005)
        if np.all(np.abs(freq - probs) <= tol):
            continue
        best = np.flatnonzero(q_row == q_row.max())
        if epsilon == 0.0 and best.size > 1 and freq[best[0]] > 0.99:
            fail(ex, f"{what}: the tied best actions {best.tolist()} should each come up "
                     f"{1 / best.size:.0%} of the time, but action {best[0]} came up {freq[best[0]]:.1%} of "
                     f"{N_DRAWS} draws. Ties are always broken toward the lowest index (what np.argmax does); "
                     "pick uniformly among all the best actions instead.")
        fail(ex, f"{what}: over {N_DRAWS} draws the action frequencies were {np.round(freq, 3).tolist()}, "
                 f"expected about {np.round(probs, 3).tolist()}")
    passed(ex, 1 + len(cases))

"""The chapter 02 checks accept correct answers and reject the stub and classic planted bugs."""

from __future__ import annotations

import numpy as np
import pytest

from irl_course.checks import ExerciseCheckFailed, ch02


# -- correct answers --------------------------------------------------------------------------
def good_td_target(reward, next_q_value, gamma, terminated):
    return reward if terminated else reward + gamma * next_q_value


def good_q_update(q, s, a, r, s_next, terminated, alpha, gamma):
    target = r if terminated else r + gamma * np.max(q[s_next])
    q[s, a] += alpha * (target - q[s, a])


def good_first_visit(states, actions):
    seen, mask = set(), np.zeros(len(states), dtype=bool)
    for t, pair in enumerate(zip(states.tolist(), actions.tolist())):
        mask[t] = pair not in seen
        seen.add(pair)
    return mask


def good_epsilon_greedy(q_row, epsilon, rng):
    if rng.random() < epsilon:
        return int(rng.integers(q_row.size))
    return int(rng.choice(np.flatnonzero(q_row == q_row.max())))


def stub(*args, **kwargs):
    raise NotImplementedError


CHECKS = [ch02.td_target, ch02.q_learning_update, ch02.first_visit_mask, ch02.epsilon_greedy]


def test_correct_answers_pass(capsys):
    ch02.td_target(good_td_target)
    ch02.q_learning_update(good_q_update)
    ch02.first_visit_mask(good_first_visit)
    ch02.epsilon_greedy(good_epsilon_greedy)
    assert capsys.readouterr().out.count("\u2714") == 4


def test_library_epsilon_greedy_passes(capsys):
    from irl_course.tabular import epsilon_greedy
    ch02.epsilon_greedy(epsilon_greedy)
    assert "\u2714" in capsys.readouterr().out


def test_library_q_learning_agrees_with_the_hand_solved_update():
    """The first hand-solved case of 2.2 is the update line of irl_course.tabular.q_learning."""
    q = ch02.q_table()
    s, a, r, s_next, alpha, gamma = 0, 1, -1.0, 1, 0.5, 0.9
    target = r + gamma * q[s_next].max()  # as in q_learning.py
    q[s, a] += alpha * (target - q[s, a])
    assert q[s, a] == pytest.approx(1.8)


@pytest.mark.parametrize("check", CHECKS)
def test_stub_says_not_implemented(check):
    with pytest.raises(ExerciseCheckFailed, match="not implemented yet"):
        check(stub)


# -- planted bugs: 2.1 TD target --------------------------------------------------------------
@pytest.mark.parametrize("bug, message", [
    (lambda r, nq, gamma, terminated: r + gamma * nq, "no next state to bootstrap"),       # ignores termination
    (lambda r, nq, gamma, terminated: r if terminated is True else r + gamma * nq,         # misses np.bool_
     "no next state to bootstrap"),
    (lambda r, nq, gamma, terminated: r if terminated else r + nq, "expected 5.5"),         # forgets gamma
    (lambda r, nq, gamma, terminated: 0.0 if terminated else r + gamma * nq, "expected 1"),  # drops the last reward
    (lambda r, nq, gamma, terminated: np.array([r + gamma * nq]), "single number"),        # an array, not a number
])
def test_td_target_bugs_are_caught(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=message):
        ch02.td_target(bug)


# -- planted bugs: 2.2 Q-learning update ------------------------------------------------------
def q_update_with(next_value, *, respect_terminal=True, in_place=True):
    def update(q, s, a, r, s_next, terminated, alpha, gamma):
        target = r if (terminated and respect_terminal) else r + gamma * next_value(q, s_next, a)
        if not in_place:
            q = q.copy()
        q[s, a] += alpha * (target - q[s, a])
        return q
    return update


def q_update_wrong_entry(q, s, a, r, s_next, terminated, alpha, gamma):
    target = r if terminated else r + gamma * q[s_next].max()
    q[s_next, a] += alpha * (target - q[s, a])  # writes to the next state's entry


def q_update_whole_row(q, s, a, r, s_next, terminated, alpha, gamma):
    target = r if terminated else r + gamma * q[s_next].max()
    q[s] += alpha * (target - q[s])  # updates every action of s


@pytest.mark.parametrize("bug, message", [
    (q_update_with(lambda q, s2, a: q[s2, a]), "uses q\\[s_next, a\\]"),                        # Sarsa-like target
    (q_update_with(lambda q, s2, a: q[s2].max(), respect_terminal=False), "bootstraps"),       # ignores termination
    (q_update_with(lambda q, s2, a: q[s2].max(), in_place=False), "not changed"),              # returns a copy
    (q_update_with(lambda q, s2, a: q[s2].min()), "expected 1.8"),                             # min instead of max
    (q_update_wrong_entry, "only q\\[0, 1\\] may change"),
    (q_update_whole_row, "only q\\[0, 1\\] may change"),
])
def test_q_update_bugs_are_caught(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=message):
        ch02.q_learning_update(bug)


# -- planted bugs: 2.3 first-visit mask -------------------------------------------------------
def first_state_only(states, actions):
    mask = np.zeros(states.size, dtype=bool)
    mask[np.unique(states, return_index=True)[1]] = True
    return mask


def pairs_encoded_with_four_actions(states, actions):
    pairs = states * 4 + actions  # assumes at most 4 actions: (0, 5) and (1, 1) collide
    mask = np.zeros(pairs.size, dtype=bool)
    mask[np.unique(pairs, return_index=True)[1]] = True
    return mask


@pytest.mark.parametrize("bug, message", [
    (lambda states, actions: np.ones(len(states), dtype=bool), "every-visit"),       # every visit counted
    (first_state_only, "first visit of each \\*state\\*"),                              # ignores the action
    (pairs_encoded_with_four_actions, "expected \\[True, True, False\\]"),              # pair encoding collides
    (lambda states, actions: good_first_visit(states, actions).astype(int), "dtype bool"),  # 0/1 ints
    (lambda states, actions: good_first_visit(states, actions).tolist(), "numpy bool array"),  # a list
    (lambda states, actions: good_first_visit(states, actions)[:-1] if len(states) else
        good_first_visit(states, actions), "shape"),                                    # drops the last step
])
def test_first_visit_bugs_are_caught(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=message):
        ch02.first_visit_mask(bug)


# -- planted bugs: 2.4 epsilon-greedy ---------------------------------------------------------
def eg_argmax_ties(q_row, epsilon, rng):
    if rng.random() < epsilon:
        return int(rng.integers(q_row.size))
    return int(np.argmax(q_row))  # ties always go to the lowest index


def eg_explore_non_greedy_only(q_row, epsilon, rng):
    best = np.flatnonzero(q_row == q_row.max())
    if rng.random() < epsilon:
        others = np.setdiff1d(np.arange(q_row.size), best)
        return int(rng.choice(others if others.size else best))
    return int(rng.choice(best))


def eg_ignores_epsilon(q_row, epsilon, rng):
    return int(rng.choice(np.flatnonzero(q_row == q_row.max())))


def eg_inverted_epsilon(q_row, epsilon, rng):
    if rng.random() < 1 - epsilon:  # explores with probability 1 - epsilon
        return int(rng.integers(q_row.size))
    return int(rng.choice(np.flatnonzero(q_row == q_row.max())))


@pytest.mark.parametrize("bug, message", [
    (eg_argmax_ties, "Ties are always broken toward the lowest index"),
    (lambda q_row, epsilon, rng: float(good_epsilon_greedy(q_row, epsilon, rng)), "int action index"),
    (lambda q_row, epsilon, rng: np.array([good_epsilon_greedy(q_row, epsilon, rng)]), "int action index"),
    (lambda q_row, epsilon, rng: bool(good_epsilon_greedy(q_row, epsilon, rng)), "int action index"),
    (eg_explore_non_greedy_only, "frequencies"),
    (eg_ignores_epsilon, "epsilon=1.0"),
    (eg_inverted_epsilon, "frequencies"),
    (lambda q_row, epsilon, rng: int(rng.integers(q_row.size + 1)), "must be an int in"),  # off by one
])
def test_epsilon_greedy_bugs_are_caught(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=message):
        ch02.epsilon_greedy(bug)


@pytest.mark.parametrize("seed", range(5))
def test_epsilon_greedy_check_is_not_flaky_for_correct_answers(seed, monkeypatch, capsys):
    """A correct answer that consumes the generator differently must still pass: shift the draws."""
    def shifted(q_row, epsilon, rng, _extra=np.random.default_rng(seed)):
        _extra.random()                           # unrelated randomness, consumed in between
        if rng.random() < epsilon:
            return int(rng.integers(q_row.size))
        best = np.flatnonzero(q_row == q_row.max())
        return int(best[int(_extra.integers(best.size))])
    ch02.epsilon_greedy(shifted)
    assert "\u2714" in capsys.readouterr().out


def test_a_crash_in_learner_code_is_reported_with_its_cause():
    def crashes(states, actions):
        return states[len(states) + 10]
    with pytest.raises(ExerciseCheckFailed, match="IndexError"):
        ch02.first_visit_mask(crashes)


def test_hand_solved_first_visit_cases_match_the_library():
    from irl_course.tabular.monte_carlo import visit_mask
    for states, actions, expected in [([0, 1, 0, 2, 0], [1, 1, 1, 0, 0], [1, 1, 0, 1, 1]),
                                      ([0, 1, 0], [5, 1, 5], [1, 1, 0])]:
        got = visit_mask(np.array(states), np.array(actions), 6, first_visit=True)
        np.testing.assert_array_equal(got, np.array(expected, dtype=bool))

"""The chapter 01 checks accept correct answers and reject the stub and classic planted bugs."""

from __future__ import annotations

import numpy as np
import pytest

from irl_course.checks import ExerciseCheckFailed, ch01


# -- correct answers --------------------------------------------------------------------------
def good_return(rewards, gamma):
    return float(sum(r * gamma**t for t, r in enumerate(rewards)))


def good_backup(P, R, gamma, V):
    return R + gamma * np.einsum("ijk,k->ij", P, V)


def make_vi(backup, *, use_max=True, integer_policy=True, sweeps=None):
    def value_iteration(P, R, gamma, tol=1e-10, max_iter=100_000):
        V = np.zeros(R.shape[0])
        for i in range(sweeps or max_iter):
            Q = backup(P, R, gamma, V)
            V_new = Q.max(axis=1) if use_max else Q.min(axis=1)
            done = np.max(np.abs(V_new - V)) < tol
            V = V_new
            if done:
                break
        policy = np.argmax(backup(P, R, gamma, V), axis=1)
        return V, (policy if integer_policy else policy.astype(float))
    return value_iteration


def stub(*args, **kwargs):
    raise NotImplementedError


def test_correct_answers_pass(capsys):
    ch01.discounted_return(good_return)
    ch01.bellman_backup(good_backup)
    ch01.value_iteration(make_vi(good_backup))
    assert capsys.readouterr().out.count("\u2714") == 3


@pytest.mark.parametrize("check", [ch01.discounted_return, ch01.bellman_backup, ch01.value_iteration])
def test_stub_says_not_implemented(check):
    with pytest.raises(ExerciseCheckFailed, match="not implemented yet"):
        check(stub)


# -- planted bugs -----------------------------------------------------------------------------
@pytest.mark.parametrize("bug, message", [
    (lambda rewards, gamma: float(sum(r * gamma ** (t + 1) for t, r in enumerate(rewards))), "expected 1.75"),  # discounts R_1
    (lambda rewards, gamma: float(sum(rewards)), "expected 1.75"),                                              # forgets gamma
    (lambda rewards, gamma: np.asarray(rewards) * gamma ** np.arange(len(rewards)), "single number"),          # returns the terms
])
def test_return_bugs_are_caught(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=message):
        ch01.discounted_return(bug)


@pytest.mark.parametrize("bug, message", [
    (lambda P, R, gamma, V: R + gamma * V[: R.shape[1]], "expected"),       # no expectation over s' (broadcasts!)
    (lambda P, R, gamma, V: R + gamma * (P @ V).max(axis=1), "shape"),      # wrong shape after a max
    (lambda P, R, gamma, V: R + (P @ V), "gamma is forgotten"),             # forgets gamma
    (lambda P, R, gamma, V: (R + gamma * (P @ V)).tolist(), "numpy array"),  # a list, not an array
])
def test_backup_bugs_are_caught(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=message):
        ch01.bellman_backup(bug)


@pytest.mark.parametrize("bug, message", [
    (make_vi(good_backup, use_max=False), "expected"),          # min instead of max
    (make_vi(good_backup, integer_policy=False), "integers"),   # float policy
    (make_vi(good_backup, sweeps=1), "expected"),               # stops after one sweep
    (lambda P, R, gamma, tol=1e-10: np.zeros(2), "pair"),       # returns only V
])
def test_value_iteration_bugs_are_caught(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=message):
        ch01.value_iteration(bug)


def test_a_crash_in_learner_code_is_reported_with_its_cause():
    def crashes(rewards, gamma):
        return rewards[10]
    with pytest.raises(ExerciseCheckFailed, match="IndexError"):
        ch01.discounted_return(crashes)


def test_hand_solved_mdp_matches_library():
    from irl_course.tabular import FiniteMDP, value_iteration
    P, R, gamma = ch01.stay_or_go()
    V, policy = value_iteration(FiniteMDP(P, R, gamma), tol=1e-10)
    np.testing.assert_allclose(V, [18.0, 20.0], atol=1e-8)
    np.testing.assert_array_equal(policy, [1, 0])

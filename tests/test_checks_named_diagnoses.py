"""The classic bugs get a named diagnosis, not only "expected X, got Y": a forgotten gamma, a mean over actions
in place of the max (chapters 01-03; GAE's truncation-as-termination and forgotten gamma are in
test_checks_ch04.py, SAC's soft target in test_checks_ch05.py). Each planted bug must fail its check with a
message that starts with the exercise's label and names the mistake."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from irl_course.checks import ExerciseCheckFailed, ch01, ch02, ch03


# -- chapter 01 ----------------------------------------------------------------------------------
def return_without_gamma(rewards, gamma):
    return float(sum(rewards))


def backup_without_gamma(P, R, gamma, V):
    return R + np.einsum("ijk,k->ij", P, V)


def value_iteration_with_mean(P, R, gamma, tol=1e-10):
    V = np.zeros(R.shape[0])
    for _ in range(100_000):
        Q = R + gamma * np.einsum("ijk,k->ij", P, V)
        V_new = Q.mean(axis=1)
        if np.max(np.abs(V_new - V)) < tol:
            V = V_new
            break
        V = V_new
    return V, np.argmax(R + gamma * np.einsum("ijk,k->ij", P, V), axis=1)


# -- chapter 02 ----------------------------------------------------------------------------------
def td_target_without_gamma(reward, next_q_value, gamma, terminated):
    return float(reward) if terminated else float(reward + next_q_value)


def q_update_with(bootstrap):
    def q_learning_update(q, s, a, r, s_next, terminated, alpha, gamma):
        target = r if terminated else r + bootstrap(q[s_next], gamma)
        q[s, a] += alpha * (target - q[s, a])
    return q_learning_update


# -- chapter 03 ----------------------------------------------------------------------------------
def dqn_target_with(reduce, *, use_gamma=True):
    def td_target(target_net, rewards, next_obs, terminated, truncated, gamma):
        with torch.no_grad():
            next_q = reduce(target_net(next_obs))
        return rewards + (gamma if use_gamma else 1.0) * (~terminated).float() * next_q
    return td_target


BUGS = [
    (ch01.discounted_return, return_without_gamma, "gamma is forgotten"),
    (ch01.bellman_backup, backup_without_gamma, "gamma is forgotten"),
    (ch01.value_iteration, value_iteration_with_mean, "the \\*mean\\* over actions"),
    (ch02.td_target, td_target_without_gamma, "gamma is forgotten"),
    (ch02.q_learning_update, q_update_with(lambda row, g: g * row.mean()), "the \\*mean\\* over a'"),
    (ch02.q_learning_update, q_update_with(lambda row, g: row.max()), "gamma is forgotten"),
    (ch03.td_target, dqn_target_with(lambda q: q.mean(dim=1)), "the \\*mean\\* of Q\\(s', .\\)"),
    (ch03.td_target, dqn_target_with(lambda q: q.max(dim=1).values, use_gamma=False), "gamma is forgotten"),
]


@pytest.mark.parametrize("check,bug,diagnosis", BUGS, ids=[f"{c.__name__}-{b.__name__}-{i}" for i, (c, b, _) in enumerate(BUGS)])
def test_the_classic_bug_is_named(check, bug, diagnosis):
    with pytest.raises(ExerciseCheckFailed, match="^" + check.exercise.replace("(", r"\(").replace(")", r"\)")
                       .replace(".", r"\.") + ": .*" + diagnosis):
        check(bug)


def test_the_right_answers_still_pass(capsys):
    ch02.q_learning_update(q_update_with(lambda row, g: g * row.max()))
    ch03.td_target(dqn_target_with(lambda q: q.max(dim=1).values))
    assert capsys.readouterr().out.count("\u2714") == 2

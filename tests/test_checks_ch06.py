"""The chapter 06 checks accept correct answers and reject the stub and classic planted bugs."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import logsumexp

from irl_course.checks import ExerciseCheckFailed, ch06


def good_fe(episodes, gamma):
    return np.mean([gamma ** np.arange(len(e)) @ e for e in episodes], axis=0)


def good_rows(P, gamma, pi, s):
    S, A = P.shape[:2]
    P_pi = P[np.arange(S), pi]
    inv = np.linalg.inv(np.eye(S) - gamma * P_pi)
    return np.array([(P_pi[s] - P[s, a]) @ inv for a in range(A) if a != pi[s]])


def good_projection(mu_E, mu_bar, mu_new):
    step = mu_new - mu_bar
    alpha = np.clip(step @ (mu_E - mu_bar) / (step @ step), 0, 1)
    return mu_bar + alpha * step


def good_soft(P, reward, V_next):
    Q = reward[:, None] + P @ V_next
    return Q, logsumexp(Q, axis=1)


def stub(*args, **kwargs):
    raise NotImplementedError


CASES = [
    (ch06.feature_expectations, good_fe, [
        lambda eps, g: np.sum([g ** np.arange(len(e)) @ e for e in eps], axis=0),          # no average
        lambda eps, g: np.mean([g ** np.arange(1, len(e) + 1) @ e for e in eps], axis=0),  # discount from gamma^1
        lambda eps, g: np.mean([g ** np.arange(len(e) - 1) @ e[:-1] for e in eps], axis=0),  # drops s_T
    ]),
    (ch06.lp_constraint_rows, good_rows, [
        lambda P, g, pi, s: -good_rows(P, g, pi, s),                                        # sign flipped
        lambda P, g, pi, s: np.array([(P[s, pi[s]] - P[s, a]) @ np.linalg.inv(np.eye(len(pi)) - g * P[np.arange(len(pi)), pi])
                                      for a in range(P.shape[1])]),                         # keeps the expert's row
        lambda P, g, pi, s: np.array([(P[s, pi[s]] - P[s, a]) for a in range(P.shape[1]) if a != pi[s]]),  # no inverse
    ]),
    (ch06.projection_step, good_projection, [
        lambda E, b, n: n.copy(),                                                           # jump to mu_new
        lambda E, b, n: b + ((n - b) @ (E - b)) / np.linalg.norm(n - b) * (n - b),          # divides by |step| only
        lambda E, b, n: b + ((n - b) @ (E - b)) / ((n - b) @ (n - b)) * (n - b),            # unclipped
    ]),
    (ch06.soft_bellman_backup, good_soft, [
        lambda P, r, V: ((r[:, None] + P @ V), (r[:, None] + P @ V).max(axis=1)),           # hard max
        lambda P, r, V: ((P @ V), logsumexp(P @ V, axis=1)),                                # forgets the reward
        lambda P, r, V: ((r[:, None] + P @ V), np.log(np.mean(np.exp(r[:, None] + P @ V), axis=1))),  # mean, not sum
    ]),
]


@pytest.mark.parametrize("check, good, bugs", CASES, ids=lambda x: getattr(x, "__name__", ""))
def test_check(check, good, bugs, capsys):
    check(good)
    assert "passed" in capsys.readouterr().out
    with pytest.raises(ExerciseCheckFailed, match="not implemented yet"):
        check(stub)
    for bug in bugs:
        with pytest.raises(ExerciseCheckFailed):
            check(bug)

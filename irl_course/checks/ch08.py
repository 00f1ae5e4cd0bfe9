"""Checks for exercises/08_rl_complexity.ipynb: the RLC score, the not-achievable rule, the ranking.

Hand-worked cases (the thesis' Table 4.3, use case 1, and two made-up ones):

* x = [3, 1, 3, 3], w = [0.8, 0.2, 0.8, 0.8]:  w . x = 2.4 + 0.2 + 2.4 + 2.4 = 7.4, sum(w) = 2.6,
  S = 7.4 / 2.6 = 2.846 (the weights do not sum to 1, so forgetting the division shows);
* x = [1, 1, 1, 5], w = [1, 1, 1, 1]:  S = 8 / 4 = 2.0, yet the 5 makes it not achievable;
* x = [2, 4], w = [3, 1]:  S = (6 + 4) / 4 = 2.5 (the score works for any number of variables).
"""

from __future__ import annotations

import numpy as np

from irl_course.checks import call, exercise, expect_scalar, fail, passed


def _thesis_cases() -> list[tuple[str, np.ndarray, np.ndarray]]:
    from irl_course.robot import rlc

    return [(c.name, c.x.astype(int), c.w.copy()) for c in rlc.thesis_use_cases()]


@exercise("Exercise 8.1 (RLC score)")
def rlc_score(fn) -> None:
    """Exercise 8.1: ``fn(x, w)`` returns S = w . x / sum(w) (thesis Eq. 4.2) as one number."""
    ex = "Exercise 8.1 (RLC score)"
    cases = [
        (np.array([3, 1, 3, 3]), np.array([0.8, 0.2, 0.8, 0.8]), 7.4 / 2.6),
        (np.array([1, 1, 1, 5]), np.array([1.0, 1.0, 1.0, 1.0]), 2.0),
        (np.array([2, 4]), np.array([3.0, 1.0]), 2.5),
        (np.array([1, 1, 3, 4]), np.array([0.5, 0.5, 0.8, 1.0]), 7.4 / 2.8),   # DMRI 1: 0.5 + 0.5 + 2.4 + 4.0
        (np.array([5, 1]), np.array([0.0, 2.0]), 1.0),                          # a zero weight ignores its score
    ]
    for x, w, answer in cases:
        got = call(ex, fn, x.copy(), w.copy())
        what = f"rlc_score(x={x.tolist()}, w={w.tolist()})"
        if isinstance(got, (int, float, np.integer, np.floating)) and np.isclose(float(got), float(w @ x)) \
                and not np.isclose(w.sum(), 1.0):
            fail(ex, f"{what}: expected {answer:.6g}, got {float(got):.6g} = w . x. "
                     "Did you forget to divide by sum(w) (Eq. 4.2)?")
        expect_scalar(ex, what, got, answer, atol=1e-9)
    passed(ex, len(cases))


@exercise("Exercise 8.2 (not-achievable rule)")
def is_achievable(fn) -> None:
    """Exercise 8.2: ``fn(x)`` is False when any general variable is scored 5, else True."""
    ex = "Exercise 8.2 (not-achievable rule)"
    cases = [
        ([1, 1, 1, 1], True),
        ([4, 4, 4, 4], True),      # very complex everywhere, but nothing is impossible
        ([4, 1, 5, 5], False),     # LSR 3 of Table 4.5
        ([1, 1, 1, 5], False),     # one 5 is enough, even though S is low
        ([5, 1, 1, 1], False),
        ([3, 4, 2, 4], True),
        ([5, 5, 5, 5], False),
    ]
    for x, answer in cases:
        got = call(ex, fn, np.array(x))
        if not isinstance(got, (bool, np.bool_)):
            fail(ex, f"is_achievable({x}) should return True or False, but it returned {type(got).__name__} {got!r}")
        if bool(got) != answer:
            why = ("a 5 on any one variable makes the use case not achievable" if not answer
                   else "only a score of 5 makes a use case not achievable; 4 is 'very complex'")
            fail(ex, f"is_achievable({x}): expected {answer}, got {bool(got)} ({why})")
    passed(ex, len(cases))


@exercise("Exercise 8.3 (ranking)")
def rank_use_cases(fn) -> None:
    """Exercise 8.3: ``fn(cases)`` takes (name, x, w) triples and returns the names of the achievable
    ones from the lowest to the highest RLC score (thesis Table 4.9 without its last row)."""
    ex = "Exercise 8.3 (ranking)"
    cases = _thesis_cases()
    expected = ["I-MP 1", "I-MP 2", "I-MP 3", "LSR 1", "LSR 2", "DMRI 1", "DMRI 2", "I-PP 1", "I-PP 2",
                "DMRI 3", "RN 1", "I-PP 3", "RN 2", "RN 3"]
    got = call(ex, fn, [(n, x.copy(), w.copy()) for n, x, w in cases])
    if not isinstance(got, (list, tuple)) or not all(isinstance(n, str) for n in got):
        fail(ex, f"rank_use_cases should return a list of use-case names, got {type(got).__name__} {str(got)[:80]}")
    got = list(got)
    if "LSR 3" in got:
        fail(ex, "LSR 3 has reward = 5 and simulation = 5: it is not achievable and stays out of the ranking")
    if got == expected[::-1]:
        fail(ex, "the order is reversed: rank from the lowest (least complex) to the highest RLC score")
    if got != expected:
        fail(ex, f"expected {expected}, got {got}")
    tiny = [("hard", np.array([4, 4, 4, 4]), np.ones(4)), ("easy", np.array([1, 2, 1, 1]), np.ones(4)),
            ("blocked", np.array([1, 1, 1, 5]), np.ones(4))]
    got = call(ex, fn, tiny)
    if list(got) != ["easy", "hard"]:
        fail(ex, f"for three made-up use cases expected ['easy', 'hard'] ('blocked' has a 5), got {list(got)}")
    passed(ex, 2)

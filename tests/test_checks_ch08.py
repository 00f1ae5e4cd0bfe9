"""The chapter 08 checks accept correct answers and reject the stub and classic planted bugs."""

from __future__ import annotations

import numpy as np
import pytest

from irl_course.checks import ExerciseCheckFailed, ch08


# -- correct answers --------------------------------------------------------------------------
def good_score(x, w):
    return float(np.dot(w, x) / np.sum(w))


def good_achievable(x):
    return not bool(np.any(np.asarray(x) == 5))


def make_rank(score=good_score, achievable=good_achievable, *, keep_all=False, reverse=False):
    def rank_use_cases(cases):
        kept = [(name, score(x, w)) for name, x, w in cases if keep_all or achievable(x)]
        return [name for name, _ in sorted(kept, key=lambda pair: pair[1], reverse=reverse)]
    return rank_use_cases


def stub(*args, **kwargs):
    raise NotImplementedError


def test_correct_answers_pass(capsys):
    ch08.rlc_score(good_score)
    ch08.is_achievable(good_achievable)
    ch08.is_achievable(lambda x: bool(max(x) < 5))
    ch08.rank_use_cases(make_rank())
    assert capsys.readouterr().out.count("\u2714") == 4


@pytest.mark.parametrize("check", [ch08.rlc_score, ch08.is_achievable, ch08.rank_use_cases])
def test_stub_says_not_implemented(check):
    with pytest.raises(ExerciseCheckFailed, match="not implemented yet"):
        check(stub)


# -- planted bugs -----------------------------------------------------------------------------
@pytest.mark.parametrize("bug, message", [
    (lambda x, w: float(np.dot(w, x)), "forget to divide by sum"),                 # no normalisation
    (lambda x, w: float(np.dot(w, x) / len(x)), "expected 2.84615"),               # divides by the count
    (lambda x, w: float(np.mean(x)), "expected 2.84615"),                          # ignores the weights
    (lambda x, w: np.asarray(w) * np.asarray(x) / np.sum(w), "single number"),     # forgets to sum
    (lambda x, w: float(np.dot(w, x) / np.sum(x)), "expected"),                    # divides by the wrong sum
])
def test_score_bugs_are_caught(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=message):
        ch08.rlc_score(bug)


@pytest.mark.parametrize("bug, message", [
    (lambda x: not bool(np.any(np.asarray(x) > 5)), r"\[4, 1, 5, 5\]\): expected False"),   # > 5 never fires
    (lambda x: not bool(np.any(np.asarray(x) >= 4)), r"\[4, 4, 4, 4\]\): expected True"),   # 4 is not 5
    (lambda x: good_score(x, np.ones(len(x))) < 4.5, r"\[4, 1, 5, 5\]\): expected False"),  # judges the mean, not each
    (lambda x: not bool(np.all(np.asarray(x) == 5)), r"\[4, 1, 5, 5\]\): expected False"),  # all instead of any
    (lambda x: "yes" if good_achievable(x) else "no", "True or False"),                   # not a bool
])
def test_achievable_bugs_are_caught(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=message):
        ch08.is_achievable(bug)


@pytest.mark.parametrize("bug, message", [
    (make_rank(keep_all=True), "LSR 3"),
    (make_rank(reverse=True), "reversed"),
    (make_rank(score=lambda x, w: float(np.dot(w, x))), "expected"),      # ranks by w . x
    (lambda cases: [(name, good_score(x, w)) for name, x, w in cases], "list of use-case names"),
])
def test_rank_bugs_are_caught(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=message):
        ch08.rank_use_cases(bug)


def test_a_crash_in_learner_code_is_reported_with_its_cause():
    with pytest.raises(ExerciseCheckFailed, match="ZeroDivisionError"):
        ch08.rlc_score(lambda x, w: 1 / 0)


def test_check_answers_agree_with_the_library():
    from irl_course.robot import rlc

    assert rlc.rlc_score([3, 1, 3, 3], [0.8, 0.2, 0.8, 0.8]) == pytest.approx(7.4 / 2.6)
    assert rlc.is_achievable([4, 4, 4, 4]) and not rlc.is_achievable([1, 1, 1, 5])

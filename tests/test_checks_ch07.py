"""The chapter 07 checks accept correct answers and reject the stub and classic planted bugs."""

from __future__ import annotations

import numpy as np
import pytest

from irl_course.checks import ExerciseCheckFailed, ch07


def good_d_loss(d_e, d_p):
    return float(-np.mean(np.log(d_e)) - np.mean(np.log(1 - d_p)))


def good_reward(d):
    return -np.log(1 - d)


def good_bc(logits, actions):
    z = logits - logits.max(axis=1, keepdims=True)
    log_p = z - np.log(np.exp(z).sum(axis=1, keepdims=True))
    return float(-np.mean(log_p[np.arange(len(actions)), actions]))


def stub(*args, **kwargs):
    raise NotImplementedError


def test_correct_answers_pass(capsys):
    ch07.discriminator_loss(good_d_loss)
    ch07.gail_reward(good_reward)
    ch07.bc_loss(good_bc)
    assert capsys.readouterr().out.count("passed") == 3


@pytest.mark.parametrize("check", [ch07.discriminator_loss, ch07.gail_reward, ch07.bc_loss])
def test_stub_says_not_implemented(check):
    with pytest.raises(ExerciseCheckFailed, match="not implemented yet"):
        check(stub)


def test_labels_swapped_is_caught():
    with pytest.raises(ExerciseCheckFailed, match="expected"):
        ch07.discriminator_loss(lambda d_e, d_p: float(-np.mean(np.log(1 - d_e)) - np.mean(np.log(d_p))))


def test_reward_sign_flipped_is_caught():
    with pytest.raises(ExerciseCheckFailed, match="sign flipped"):
        ch07.gail_reward(lambda d: np.log(1 - d))
    with pytest.raises(ExerciseCheckFailed, match="sign flipped"):
        ch07.gail_reward(lambda d: np.log(d))  # log D: the other reward, always negative
    with pytest.raises(ExerciseCheckFailed, match="numpy array"):
        ch07.gail_reward(lambda d: (-np.log(1 - d)).tolist())


def test_bc_loss_bugs_are_caught():
    def naive(logits, actions):  # unstable softmax: overflows on the 1000-logit row
        p = np.exp(logits) / np.exp(logits).sum(axis=1, keepdims=True)
        return float(-np.mean(np.log(p[np.arange(len(actions)), actions])))

    def summed(logits, actions):  # sum instead of mean
        return good_bc(logits, actions) * len(actions)

    def wrong_axis(logits, actions):  # softmax over the batch axis
        z = logits - logits.max(axis=0, keepdims=True)
        log_p = z - np.log(np.exp(z).sum(axis=0, keepdims=True))
        return float(-np.mean(log_p[np.arange(len(actions)), actions]))

    for bug in (summed, wrong_axis):
        with pytest.raises(ExerciseCheckFailed):
            ch07.bc_loss(bug)
    with np.errstate(all="ignore"), pytest.raises(ExerciseCheckFailed):
        ch07.bc_loss(naive)

"""The chapter 05 checks accept correct answers and reject the stub and classic planted bugs."""

from __future__ import annotations

import numpy as np
import pytest

from irl_course.checks import ExerciseCheckFailed, ch05


# -- correct answers and planted bugs ---------------------------------------------------------
def make_target(*, use_targets=True, mask=True, target_critic_only=False):
    def critic_target(rewards, next_obs, terminated, gamma, actor, critic, actor_targ, critic_targ):
        mu = actor_targ if use_targets and not target_critic_only else actor
        q = critic_targ if use_targets or target_critic_only else critic
        not_done = 1.0 - terminated.astype(float) if mask else 1.0
        return rewards + gamma * not_done * q(next_obs, mu(next_obs))
    return critic_target


def make_polyak(*, swapped=False, hard=False):
    def polyak_update(target_params, source_params, tau):
        if hard:
            return [s.copy() for s in source_params]
        if swapped:
            return [tau * t + (1 - tau) * s for t, s in zip(target_params, source_params)]
        return [(1 - tau) * t + tau * s for t, s in zip(target_params, source_params)]
    return polyak_update


def make_log_prob(*, correction=True, sign=1.0, summed=True):
    def tanh_gaussian_log_prob(u, mean, log_std):
        log_n = -0.5 * ((u - mean) / np.exp(log_std)) ** 2 - log_std - 0.5 * np.log(2 * np.pi)
        if correction:
            log_n = log_n - sign * np.log(1 - np.tanh(u) ** 2 + 0.0)
        return log_n.sum(-1) if summed else log_n
    return tanh_gaussian_log_prob


def make_temperature(*, sign=1.0, entropy_sign=1.0, use_alpha=False):
    def temperature_loss(log_alpha, log_probs, target_entropy):
        a = np.exp(log_alpha) if use_alpha else log_alpha
        return float(-sign * a * np.mean(log_probs + entropy_sign * target_entropy))
    return temperature_loss


def stub(*args):
    raise NotImplementedError


CHECKS = [
    (ch05.critic_target, make_target(), [make_target(use_targets=False), make_target(mask=False),
                                         make_target(target_critic_only=True),
                                         make_target(use_targets=False, mask=False)]),
    (ch05.polyak_update, make_polyak(), [make_polyak(swapped=True), make_polyak(hard=True)]),
    (ch05.tanh_gaussian_log_prob, make_log_prob(), [make_log_prob(correction=False), make_log_prob(sign=-1.0),
                                                     make_log_prob(summed=False)]),
    (ch05.temperature_loss, make_temperature(), [make_temperature(sign=-1.0), make_temperature(entropy_sign=-1.0)]),
]


@pytest.mark.parametrize("check,good,bugs", CHECKS, ids=[c[0].__name__ for c in CHECKS])
def test_check_passes_the_right_answer(check, good, bugs, capsys):
    check(good)
    assert "passed" in capsys.readouterr().out


@pytest.mark.parametrize("check,good,bugs", CHECKS, ids=[c[0].__name__ for c in CHECKS])
def test_check_rejects_the_stub(check, good, bugs):
    with pytest.raises(ExerciseCheckFailed, match="not implemented yet"):
        check(stub)


@pytest.mark.parametrize("check,good,bugs", CHECKS, ids=[c[0].__name__ for c in CHECKS])
def test_check_rejects_planted_bugs(check, good, bugs):
    for bug in bugs:
        with pytest.raises(ExerciseCheckFailed):
            check(bug)


def test_messages_name_the_bug():
    with pytest.raises(ExerciseCheckFailed, match="target"):
        ch05.critic_target(make_target(use_targets=False))
    with pytest.raises(ExerciseCheckFailed, match="terminal"):
        ch05.critic_target(make_target(mask=False))
    with pytest.raises(ExerciseCheckFailed, match="without the tanh correction"):
        ch05.tanh_gaussian_log_prob(make_log_prob(correction=False))


def test_temperature_loss_in_alpha_form_is_rejected_only_by_value():
    # -alpha * mean(...) is another convention (same sign of the gradient); the exercise asks for log alpha
    with pytest.raises(ExerciseCheckFailed, match="expected"):
        ch05.temperature_loss(make_temperature(use_alpha=True))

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


# -- Exercise 5.5: SAC soft target (torch) ---------------------------------------------------
def make_soft_target(*, pick="min", entropy=1.0, detach=True, mask=True, discount=True, calls=1, use_alpha=True):
    import torch

    def sac_soft_target(rewards, next_obs, terminated, gamma, alpha, policy, q1_targ, q2_targ):
        with torch.no_grad() if detach else torch.enable_grad():
            for _ in range(calls):
                a2, logp = policy(next_obs)
            q1, q2 = q1_targ(next_obs, a2), q2_targ(next_obs, a2)
            q = {"min": torch.min, "max": torch.max, "mean": lambda a, b: (a + b) / 2, "q1": lambda a, b: a}[pick](q1, q2)
            not_done = (~terminated).float() if mask else 1.0
            return rewards + (gamma if discount else 1.0) * not_done * (q - entropy * (alpha if use_alpha else 1.0) * logp)
    return sac_soft_target


def sac_target_with_buffer_sample_reused(rewards, next_obs, terminated, gamma, alpha, policy, q1_targ, q2_targ):
    """The policy is called, but its a' is thrown away and a fixed action (as if from the buffer) is used."""
    import torch

    with torch.no_grad():
        a2, logp = policy(next_obs)
        a_old = torch.zeros_like(a2)
        q = torch.min(q1_targ(next_obs, a_old), q2_targ(next_obs, a_old))
        return rewards + gamma * (~terminated).float() * (q - alpha * logp)


SOFT_BUGS = [
    (make_soft_target(pick="max"), "max"),
    (make_soft_target(pick="mean"), "averages"),
    (make_soft_target(pick="q1"), "only Q1"),
    (make_soft_target(entropy=0.0), "entropy term is missing"),
    (make_soft_target(entropy=-1.0), "wrong sign"),
    (make_soft_target(use_alpha=False), "alpha is missing"),
    (make_soft_target(detach=False), "requires a gradient"),
    (make_soft_target(mask=False), "terminal"),
    (make_soft_target(discount=False), "gamma is missing"),
    (make_soft_target(calls=2), "called 2 times"),
    (sac_target_with_buffer_sample_reused, "expected"),
]


def test_sac_soft_target_passes_the_solution_and_rejects_the_stub(capsys):
    ch05.sac_soft_target(make_soft_target())
    assert "\u2714 Exercise 5.5 (SAC soft target)" in capsys.readouterr().out
    with pytest.raises(ExerciseCheckFailed, match=r"^Exercise 5\.5 \(SAC soft target\): .*not implemented yet"):
        ch05.sac_soft_target(stub)


@pytest.mark.parametrize("bug,diagnosis", SOFT_BUGS, ids=[d for _, d in SOFT_BUGS])
def test_sac_soft_target_names_each_planted_bug(bug, diagnosis):
    with pytest.raises(ExerciseCheckFailed, match=r"^Exercise 5\.5 \(SAC soft target\): ") as info:
        ch05.sac_soft_target(bug)
    assert diagnosis in str(info.value)



# -- Exercise 5.6: assemble TD3 ----------------------------------------------------------------
EX56 = r"^Exercise 5\.6 \(assemble TD3\): "


def _untrained_actor(env, total_steps, seed):
    """Spends the budget on random actions and returns a deterministic actor that never learned."""
    import torch

    from irl_course.deep.actor_critic_nets import DeterministicActor

    torch.manual_seed(seed)
    env.reset(seed=seed)
    for _ in range(total_steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    return DeterministicActor(3, env.action_space.low, env.action_space.high, (64, 64))


def _stochastic_actor(env, total_steps, seed):
    """SAC's actor, untrained: it returns (action, log_prob), not TD3's mu(s)."""
    from irl_course.deep.actor_critic_nets import SquashedGaussianActor

    _untrained_actor(env, total_steps, seed)
    return SquashedGaussianActor(3, env.action_space.low, env.action_space.high, (64, 64))


def _td3_over_budget(env, total_steps, seed):
    env.reset(seed=seed)
    for _ in range(total_steps + 1):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    return _untrained_actor(env, 0, seed)


def _library_trainer(name):
    """A 'loop' that hands the work to one of the library's off-policy trainers."""
    def loop(env, total_steps, seed):
        import importlib

        trainer = getattr(importlib.import_module(f"irl_course.deep.{name}"), name)
        return trainer(env, total_steps=total_steps, seed=seed).actor
    return loop


def _library_update(env, total_steps, seed):
    from irl_course.deep.td3 import td3_update

    actor = _untrained_actor(env, total_steps, seed)
    td3_update(actor, None, None, None, None, None, None, gamma=0.99, tau=0.005, target_noise=0.2,
               target_noise_clip=0.5, half=None, low=None, high=None, update_actor=True)
    return actor


@pytest.mark.parametrize("bug, message", [
    (stub, "not implemented yet"),
    (lambda env, total_steps, seed: None, "never stepped"),
    (_td3_over_budget, "the budget is total_steps"),
    (lambda env, total_steps, seed: (env.reset(), env.step(env.action_space.sample()), "actor")[-1],
     "return the trained actor"),
    (_library_trainer("td3"), r"called the library's td3\(\)"),
    (_library_trainer("ddpg"), r"called the library's ddpg\(\)"),
    (_library_trainer("sac"), r"called the library's sac\(\)"),
    (_library_update, r"called the library's td3_update\(\)"),
    (_stochastic_actor, "not a tensor of actions"),
    (_untrained_actor, "did not learn"),
], ids=["stub", "never stepped", "over budget", "returns a string", "calls td3()", "calls ddpg()", "calls sac()",
        "calls td3_update()", "returns SAC's actor", "does not learn"])
def test_train_td3_rejects_the_stub_and_broken_loops(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=EX56 + ".*" + message):
        ch05.train_td3(bug, seeds=(0, 1))


@pytest.mark.learning
@pytest.mark.parametrize("old, new", [
    ("actor_loss = -critic(o, actor(o))[0].mean()", "actor_loss = critic(o, actor(o))[0].mean()"),  # minimises Q
    ("        critic_opt.step()\n", ""),                                  # the critics stay random: Q tells nothing
], ids=["actor loss sign", "critic never stepped"])
# Measured on seeds 0-2 (OMP_NUM_THREADS=1, 5,000 steps): sign -1666, -1684, -1657; critic never stepped -1388,
# -1546, -1228; the solution -158, -756, -213, -163 on seeds 0-3.
def test_train_td3_rejects_a_planted_bug(old, new):
    """One planted bug in the solution loop, one training run (seeds (0, 1): the first failure decides)."""
    from assembled_agents import solution_function
    from portable import seeds

    buggy = solution_function("05_actor_critic.ipynb", "train_td3", replace=(old, new))
    with pytest.raises(ExerciseCheckFailed, match=EX56 + "the trained actor did not learn"):
        ch05.train_td3(buggy, seeds=seeds(0, 1))


@pytest.mark.learning
def test_train_td3_passes_the_notebook_solution(capsys):
    """The solution loop of exercises/solutions/05 passes the check (2 of 4 seeds reach the bar) on shifted seeds."""
    from assembled_agents import solution_function
    from portable import rerun_only, seeds

    rerun_only("exercise 5.6 (assemble TD3), the solution")
    ch05.train_td3(solution_function("05_actor_critic.ipynb", "train_td3"), seeds=seeds(0, 1, 2, 3))
    assert "\u2714 Exercise 5.6" in capsys.readouterr().out

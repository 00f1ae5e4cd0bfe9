"""The chapter 04 checks accept correct answers and reject the stub and classic planted bugs."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from irl_course.checks import ExerciseCheckFailed, ch04


# -- correct answers --------------------------------------------------------------------------
def good_rtg(rewards, gamma):
    out, future = np.zeros(len(rewards)), 0.0
    for t in reversed(range(len(rewards))):
        out[t] = future = rewards[t] + gamma * future
    return out


def make_gae(*, bootstrap_truncated=True, cut=True, sign=1.0, use_lam=True, gamma_in_trace=True,
             gamma_in_delta=True):
    def gae(rewards, values, next_values, terminated, truncated, gamma, lam):
        lam = lam if use_lam else 1.0
        out, running = np.zeros(len(rewards)), 0.0
        for t in reversed(range(len(rewards))):
            stop = terminated[t] or (truncated[t] and not bootstrap_truncated)
            bootstrap = (gamma if gamma_in_delta else 1.0) * (0.0 if stop else next_values[t])
            delta = rewards[t] + bootstrap - sign * values[t]
            ended = terminated[t] or truncated[t]
            running = delta + (gamma if gamma_in_trace else 1.0) * lam * (0.0 if (ended and cut) else running)
            out[t] = running
        return out
    return gae


def make_clip(*, sign=-1.0, detach=True, clip_only=False, no_min=False):
    def ppo_clip_loss(log_probs, old_log_probs, advantages, clip):
        old = old_log_probs.detach() if detach else old_log_probs
        ratio = torch.exp(log_probs - old)
        clipped = torch.clamp(ratio, 1 - clip, 1 + clip) * advantages
        if clip_only:
            return sign * clipped.mean()
        if no_min:
            return sign * torch.max(ratio * advantages, clipped).mean()
        return sign * torch.min(ratio * advantages, clipped).mean()
    return ppo_clip_loss


def make_cg(*, steepest=False, residual_sign=-1.0):
    def conjugate_gradient(A_times, b, iters):
        x, r = np.zeros_like(b), b.copy()
        p, rr = r.copy(), r @ r
        for _ in range(iters):
            if rr < 1e-30:
                break
            Ap = A_times(p)
            alpha = rr / (p @ Ap)
            x = x + alpha * p
            r = r + residual_sign * alpha * Ap
            rr_new = r @ r
            p = r.copy() if steepest else r + (rr_new / rr) * p
            rr = rr_new
        return x
    return conjugate_gradient


def stub(*args, **kwargs):
    raise NotImplementedError


CHECKS = [(ch04.reward_to_go, good_rtg), (ch04.gae, make_gae()), (ch04.ppo_clip_loss, make_clip()),
          (ch04.conjugate_gradient, make_cg())]


def test_correct_answers_pass(capsys):
    for check, solution in CHECKS:
        check(solution)
    assert capsys.readouterr().out.count("\u2714") == 4


@pytest.mark.parametrize("check", [c for c, _ in CHECKS])
def test_stub_says_not_implemented(check):
    with pytest.raises(ExerciseCheckFailed, match="not implemented yet"):
        check(stub)


# -- planted bugs -----------------------------------------------------------------------------
@pytest.mark.parametrize("bug, message", [
    (lambda rewards, gamma: np.full(len(rewards), good_rtg(rewards, gamma)[0]), "whole episode's return"),
    (lambda rewards, gamma: np.cumsum(rewards[::-1])[::-1], "gamma is forgotten"),
    (lambda rewards, gamma: np.cumsum(rewards * gamma ** np.arange(len(rewards))), "expected"),  # from the start
    (lambda rewards, gamma: list(good_rtg(rewards, gamma)), "numpy array"),
])
def test_reward_to_go_bugs_are_caught(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=message):
        ch04.reward_to_go(bug)


@pytest.mark.parametrize("bug, message", [
    (make_gae(bootstrap_truncated=False), "treats truncation as termination"),
    (make_gae(cut=False), "across episode boundaries"),
    (make_gae(gamma_in_trace=False), "gamma is forgotten in the backward recursion"),
    (make_gae(gamma_in_delta=False), "forgets gamma in the TD error"),
    (make_gae(sign=-1.0), "expected"),                          # wrong sign of V(s_t) in the TD error
    (make_gae(use_lam=False), "lambda = 0"),                    # ignores lambda
])
def test_gae_bugs_are_caught(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=r"^Exercise 4\.2 \(GAE\): .*" + message):
        ch04.gae(bug)


@pytest.mark.parametrize("bug, message", [
    (make_clip(sign=1.0), "wrong sign"),
    (make_clip(detach=False), "detach"),
    (make_clip(clip_only=True), "expected"),
    (make_clip(no_min=True), "expected"),
    (lambda lp, olp, a, c: float(make_clip()(lp, olp, a, c).detach()), "0-dimensional torch tensor"),
])
def test_ppo_clip_bugs_are_caught(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=message):
        ch04.ppo_clip_loss(bug)


@pytest.mark.parametrize("bug", [make_cg(steepest=True), make_cg(residual_sign=1.0)])
def test_conjugate_gradient_bugs_are_caught(bug):
    with pytest.raises(ExerciseCheckFailed, match="expected"):
        ch04.conjugate_gradient(bug)


def test_forming_extra_products_is_caught():
    def wasteful(A_times, b, iters):
        for _ in range(20):
            A_times(b)
        return make_cg()(A_times, b, iters)
    with pytest.raises(ExerciseCheckFailed, match="matrix-vector products"):
        ch04.conjugate_gradient(wasteful)


# -- Exercise 4.5: assemble PPO with an entropy bonus and early stopping ------------------------------
EX45 = r"^Exercise 4\.5 \(assemble PPO with an entropy bonus\): "


def _untrained_policy(env, total_steps, seed):
    """Spends the budget on random actions and returns a policy that never learned."""
    from irl_course.deep.distributions import CategoricalPolicy

    torch.manual_seed(seed)
    env.reset(seed=seed)
    for _ in range(total_steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    return CategoricalPolicy(4, 2)


def _entropy_in_the_loss(env, total_steps, seed):
    """Spends the budget on random actions and puts the policy's entropy into a loss once per rollout, as the
    variant's loop does, without learning anything: what the check sees of the entropy bonus."""
    policy = _untrained_policy(env, total_steps, seed)
    for _ in range(total_steps // 512):
        (-0.01 * policy(torch.zeros(8, 4)).entropy().mean()).backward()
    return policy


def _entropy_without_gradient(env, total_steps, seed):
    policy = _untrained_policy(env, total_steps, seed)
    with torch.no_grad():
        for _ in range(total_steps // 512):
            policy(torch.zeros(8, 4)).entropy()
    return policy


def _ppo_over_budget(env, total_steps, seed):
    env.reset(seed=seed)
    for _ in range(total_steps + 1):
        _, _, terminated, truncated, _ = env.step(0)
        if terminated or truncated:
            env.reset()
    return _untrained_policy(env, 0, seed)


def _library_trainer(env, total_steps, seed):
    from irl_course.deep.ppo import ppo

    return ppo(env, total_steps=total_steps, seed=seed, ent_coef=0.01, target_kl=0.02).actor


def _library_update(env, total_steps, seed):
    import importlib

    ppo_module = importlib.import_module("irl_course.deep.ppo")
    policy = _untrained_policy(env, total_steps, seed)
    ppo_module.ppo_update(policy, policy, None, {}, n_epochs=1, batch_size=64, clip=0.2)
    return policy


@pytest.mark.parametrize("bug, message", [
    (stub, "not implemented yet"),
    (lambda env, total_steps, seed: None, "never stepped"),
    (_ppo_over_budget, "the budget is total_steps"),
    (lambda env, total_steps, seed: (env.reset(), env.step(0), "policy")[-1], "return the trained network"),
    (_library_trainer, r"called the library's ppo\(\)"),
    (_library_update, r"called the library's ppo_update\(\)"),
    (_untrained_policy, "entropy entered the loss 0 times in 20 rollouts"),        # the chapter's loop: no bonus
    (_entropy_without_gradient, "entropy entered the loss 0 times"),
    (_entropy_in_the_loss, "did not learn"),                                        # the bonus, but no learning
], ids=["stub", "never stepped", "over budget", "returns a string", "calls ppo()", "calls ppo_update()",
        "no entropy bonus", "entropy without gradient", "does not learn"])
def test_train_ppo_rejects_the_stub_and_broken_loops(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=EX45 + ".*" + message):
        ch04.train_ppo(bug)


def test_train_ppo_puts_the_library_back():
    import importlib

    from irl_course.deep.distributions import CategoricalDist

    ppo_module = importlib.import_module("irl_course.deep.ppo")
    originals = ppo_module.ppo, ppo_module.ppo_update, CategoricalDist.entropy
    with pytest.raises(ExerciseCheckFailed):
        ch04.train_ppo(_library_trainer)
    assert (ppo_module.ppo, ppo_module.ppo_update, CategoricalDist.entropy) == originals


@pytest.mark.learning
@pytest.mark.parametrize("old, new", [
    ("library_ppo_clip_loss(log_probs, old_log_probs[idx],", "library_ppo_clip_loss(old_log_probs[idx], log_probs,"),
    ("                loss.backward()\n", "                (-loss).backward()\n"),
], ids=["log-probabilities swapped: ratio pi_old / pi", "loss maximised"])
# Measured on seeds 0-2 (OMP_NUM_THREADS=1): swapped 16, 16, 16; maximised 9, 58, 9; the solution 160-500 on seeds 0-7.
def test_train_ppo_rejects_a_planted_bug(old, new):
    """One planted bug in the solution loop, one training run (seeds (0, 1): the first failure decides)."""
    from assembled_agents import solution_function
    from portable import seeds

    buggy = solution_function("04_policy_gradients.ipynb", "train_ppo", replace=(old, new))
    with pytest.raises(ExerciseCheckFailed, match=EX45 + "the trained policy did not learn"):
        ch04.train_ppo(buggy, seeds=seeds(0, 1))


@pytest.mark.learning
def test_train_ppo_passes_the_notebook_solution(capsys):
    """The solution loop of exercises/solutions/04 passes the check (2 of 4 seeds reach the bar) on shifted seeds."""
    from assembled_agents import solution_function
    from portable import rerun_only, seeds

    rerun_only("exercise 4.5 (assemble PPO with an entropy bonus), the solution")
    ch04.train_ppo(solution_function("04_policy_gradients.ipynb", "train_ppo"), seeds=seeds(0, 1, 2, 3))
    assert "\u2714 Exercise 4.5" in capsys.readouterr().out

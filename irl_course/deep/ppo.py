"""Proximal Policy Optimization (PPO-clip; Schulman et al. 2017; thesis §3.2.3, Eq. 3.19).

One iteration:

1. play the current policy pi_old for ``n_steps`` steps in each of ``n_envs`` env copies;
2. estimate advantages with GAE(lambda) (bootstrapping through ``truncated``, not ``terminated``);
3. for ``n_epochs`` passes over the rollout in minibatches of ``batch_size``, take Adam steps on

       loss = -E[min(r A, clip(r, 1 - eps, 1 + eps) A)] + vf_coef E[(V(s) - R)^2] - ent_coef E[H(pi(.|s))]

   with the probability ratio r = pi_theta(a|s) / pi_old(a|s) = exp(log pi_theta - log pi_old), where
   log pi_old is a constant recorded during the rollout (Eq. 3.19);
4. optionally stop the epochs early, before the minibatch step that would start from a policy whose
   approximate KL(pi_old || pi_theta) already exceeds 1.5 ``target_kl`` (as SB3 does).

The learning rate and the clip range can be annealed linearly to 0 over training (RL-Zoo's CartPole
settings do both). What continuous control needs on top (obs normalisation, a state-independent
log-std, a smaller gamma on Pendulum) is switched by ``normalize_obs`` / ``log_std_init`` / ``gamma``.
"""

from __future__ import annotations

import time
from typing import Sequence

import numpy as np
import torch
from torch import nn

from irl_course.deep.distributions import make_critic, make_policy
from irl_course.deep.pg_common import (
    Collector,
    Evaluator,
    PolicyGradientResult,
    finish_history,
    frozen_policy,
    make_adam,
    make_policy_fn,
    make_vector_env,
    trainer_settings,
)
from irl_course.utils.device import resolve_device
from irl_course.utils.envs import training_eval_seed
from irl_course.utils.progress import progress as progress_bar
from irl_course.utils.validation import check_gamma, check_nonneg, check_positive, check_positive_int, check_probability


def ppo_clip_loss(log_probs: torch.Tensor, old_log_probs: torch.Tensor, advantages: torch.Tensor,
                  clip: float) -> tuple[torch.Tensor, torch.Tensor]:
    """The PPO-clip policy loss (the negative of Eq. 3.19's objective) and the fraction of clipped ratios."""
    ratio = torch.exp(log_probs - old_log_probs.detach())  # pi_theta / pi_old; pi_old is a constant
    unclipped = ratio * advantages
    clipped = torch.clamp(ratio, 1.0 - clip, 1.0 + clip) * advantages
    loss = -torch.min(unclipped, clipped).mean()  # Eq. 3.19, negated for gradient descent
    clip_fraction = ((ratio - 1.0).abs() > clip).float().mean()
    return loss, clip_fraction


def ppo_update(actor: nn.Module, critic: nn.Module, optimizer: torch.optim.Optimizer, data: dict[str, torch.Tensor],
               *, n_epochs: int, batch_size: int, clip: float, vf_coef: float = 0.5, ent_coef: float = 0.0,
               max_grad_norm: float = 0.5, target_kl: float | None = None, normalize_advantages: bool = True,
               generator: torch.Generator | None = None) -> dict[str, float]:
    """Steps 3-4 of the module docstring on one finished rollout: the whole PPO update of actor and critic.

    ``data`` is :meth:`RolloutBuffer.tensors` after :meth:`RolloutBuffer.finish` (keys ``obs``,
    ``actions``, ``log_probs`` of pi_old, ``advantages``, ``returns``). Each of ``n_epochs`` passes
    shuffles the rollout (with ``generator``) and takes one Adam step per minibatch of ``batch_size`` on
    the clipped surrogate + ``vf_coef`` x value loss - ``ent_coef`` x entropy, with the gradient norm of
    actor and critic together clipped to ``max_grad_norm``. Advantages are standardised per minibatch.
    With ``target_kl``, the passes stop before the first minibatch step whose starting policy is already
    more than 1.5 ``target_kl`` away from pi_old.

    Returns the minibatch means of ``policy_loss``, ``value_loss``, ``entropy``, ``approx_kl`` and
    ``clip_fraction``, and ``epochs``, the number of passes completed in full.
    """
    # Schulman et al. 2017, Algorithm 1 (inner loop) with the loss of Eq. 9 + value and entropy terms
    params = [*actor.parameters(), *critic.parameters()]
    n = data["obs"].shape[0]
    stats, stop = [], False
    for epoch in range(n_epochs):
        order = torch.randperm(n, generator=generator).to(data["obs"].device)
        for lo in range(0, n, batch_size):
            idx = order[lo:lo + batch_size]
            adv = data["advantages"][idx]
            if normalize_advantages and len(idx) > 1:
                adv = (adv - adv.mean()) / (adv.std() + 1e-8)
            dist = actor(data["obs"][idx])
            log_probs = dist.log_prob(data["actions"][idx])
            with torch.no_grad():  # approx KL(pi_old || pi_theta) = E[(r - 1) - log r] (low-variance form)
                log_ratio = log_probs - data["log_probs"][idx]
                approx_kl = ((log_ratio.exp() - 1) - log_ratio).mean()
            if target_kl is not None and approx_kl.item() > 1.5 * target_kl:  # step 4: early stop
                stop = True
                break
            policy_loss, clip_fraction = ppo_clip_loss(log_probs, data["log_probs"][idx], adv, clip)
            value_loss = ((critic(data["obs"][idx]).squeeze(-1) - data["returns"][idx]) ** 2).mean()
            loss = policy_loss + vf_coef * value_loss
            if ent_coef:  # the entropy bonus keeps exploration up; skip its graph when unused
                entropy = dist.entropy().mean()
                loss = loss - ent_coef * entropy
            else:
                with torch.no_grad():
                    entropy = dist.entropy().mean()
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            nn.utils.clip_grad_norm_(params, max_grad_norm)
            optimizer.step()
            stats.append(torch.stack([policy_loss.detach(), value_loss.detach(), entropy.detach(),
                                      approx_kl, clip_fraction]))
        if stop:
            break
    keys = ("policy_loss", "value_loss", "entropy", "approx_kl", "clip_fraction")
    means = torch.stack(stats).mean(0).tolist() if stats else [float("nan")] * len(keys)
    return {**dict(zip(keys, means)), "epochs": epoch + (0 if stop else 1)}


def ppo(env, *, total_steps: int, seed: int = 0, n_envs: int = 8, n_steps: int = 32, batch_size: int = 256,
        n_epochs: int = 20, gamma: float = 0.98, gae_lambda: float = 0.8, clip: float = 0.2,
        clip_anneal: bool = True, lr: float = 1e-3, lr_anneal: bool = True, vf_coef: float = 0.5,
        ent_coef: float = 0.0, max_grad_norm: float = 0.5, target_kl: float | None = None,
        normalize_advantages: bool = True, normalize_obs: bool = False, normalize_reward: bool = False,
        hidden: Sequence[int] = (64, 64), activation: str = "tanh", log_std_init: float = 0.0,
        eval_env=None, eval_every: int = 0, eval_episodes: int = 10, eval_seed: int | None = None,
        progress: bool | None = None,
        device="auto") -> PolicyGradientResult:
    """Train PPO-clip on ``env`` (a Gymnasium id, a factory, or a NEXT_STEP VectorEnv) for ``total_steps`` env steps.

    Defaults are RL-Zoo's PPO settings for CartPole-v1. For Pendulum-v1 use e.g. ``n_envs=4,
    n_steps=1024, batch_size=256, n_epochs=10, gamma=0.9, gae_lambda=0.95, clip_anneal=False,
    lr_anneal=False, normalize_obs=True, normalize_reward=True`` (as in ``benchmarks/bench_pg.py``).
    ``eval_every > 0`` runs a deterministic ``eval_episodes`` evaluation every that many env steps
    (``eval_env`` defaults to a fresh copy of ``env``; episode i resets with ``eval_seed + i``, by default
    ``seed + 10_000 + i``), recorded in ``history``.
    ``result.best_policy`` is a frozen copy of the policy at the best of them (``result.policy`` the last).
    """
    check_positive_int(total_steps=total_steps)
    check_ppo_settings(n_envs=n_envs, n_steps=n_steps, batch_size=batch_size, n_epochs=n_epochs, gamma=gamma,
                       gae_lambda=gae_lambda, clip=clip, lr=lr, vf_coef=vf_coef, ent_coef=ent_coef,
                       max_grad_norm=max_grad_norm, target_kl=target_kl)
    device = resolve_device(device)
    torch.manual_seed(seed)
    envs = make_vector_env(env, n_envs, algorithm="ppo")
    actor = make_policy(envs.single_observation_space, envs.single_action_space, hidden, activation=activation,
                        log_std_init=log_std_init, algorithm="ppo").to(device)
    critic = make_critic(envs.single_observation_space.shape[0], hidden, activation=activation).to(device)
    optimizer = make_adam([*actor.parameters(), *critic.parameters()], lr)
    collector = Collector(envs, n_steps, seed=seed, device=device, normalize_obs=normalize_obs,
                          normalize_reward=normalize_reward, gamma=gamma)
    policy = make_policy_fn(actor, collector.obs_normalizer, device)
    evaluator = Evaluator(eval_env, env, eval_every, eval_episodes, training_eval_seed(seed, eval_seed),  # keeps best
                          snapshot=lambda: frozen_policy(actor, collector.obs_normalizer, device), batched=True)
    generator = torch.Generator().manual_seed(seed)

    n_iters = max(1, int(np.ceil(total_steps / (n_envs * n_steps))))
    logs = {k: [] for k in ("steps", "policy_loss", "value_loss", "entropy", "approx_kl", "clip_fraction",
                            "epochs", "lr", "clip")}
    start, cpu_start = time.perf_counter(), time.process_time()
    for it in progress_bar(range(n_iters), desc="PPO", disable=None if progress is None else not progress):
        frac = 1.0 - it / n_iters  # 1 -> 1/n_iters: linear annealing
        lr_now, clip_now = lr * (frac if lr_anneal else 1.0), clip * (frac if clip_anneal else 1.0)
        for group in optimizer.param_groups:
            group["lr"] = lr_now

        buf = collector.collect(actor, critic)                             # step 1: rollout with pi_old
        buf.finish(collector.last_values, gamma=gamma, lam=gae_lambda)     # step 2: GAE(lambda)
        data = buf.tensors(device)
        info = ppo_update(actor, critic, optimizer, data, n_epochs=n_epochs, batch_size=batch_size,  # steps 3-4
                          clip=clip_now, vf_coef=vf_coef, ent_coef=ent_coef, max_grad_norm=max_grad_norm,
                          target_kl=target_kl, normalize_advantages=normalize_advantages, generator=generator)
        for key in ("policy_loss", "value_loss", "entropy", "approx_kl", "clip_fraction", "epochs"):
            logs[key].append(info[key])
        logs["steps"].append(collector.total_steps)
        logs["lr"].append(lr_now)
        logs["clip"].append(clip_now)
        evaluator.maybe(collector.total_steps, policy)
    train_seconds = time.perf_counter() - start - evaluator.seconds  # evaluation time is not training time
    cpu_seconds = time.process_time() - cpu_start - evaluator.cpu_seconds
    evaluator.maybe(collector.total_steps, policy, force=True)  # always judge the final policy too
    envs.close()
    return PolicyGradientResult(policy=policy, actor=actor, critic=critic, obs_normalizer=collector.obs_normalizer,
                                history=finish_history(logs, collector, evaluator), train_seconds=train_seconds,
                                cpu_seconds=cpu_seconds, eval_cpu_seconds=evaluator.cpu_seconds,
                                env_steps=collector.total_steps, best_policy=evaluator.best_policy,
                                algorithm="PPO")


def check_ppo_settings(*, n_envs, n_steps, batch_size, n_epochs, gamma, gae_lambda, clip, lr, vf_coef, ent_coef,
                       max_grad_norm, target_kl, **_other) -> None:
    """The checks ppo() makes on its settings; a ``ValueError`` names the first bad one."""
    check_positive_int(n_envs=n_envs, n_steps=n_steps, batch_size=batch_size, n_epochs=n_epochs)
    check_positive(lr=lr, clip=clip), check_gamma(gamma), check_probability(gae_lambda=gae_lambda)
    check_nonneg(vf_coef=vf_coef, ent_coef=ent_coef, max_grad_norm=max_grad_norm)
    if target_kl is not None:
        check_positive(target_kl=target_kl)


def ppo_settings(**overrides) -> dict:
    """ppo()'s settings (every keyword but the run's: env, total_steps, seed, evaluation, progress, device) at
    ppo()'s defaults, with ``overrides`` applied and checked. gail() builds its PPO from these."""
    settings = trainer_settings(ppo, overrides, name="PPO")
    check_ppo_settings(**settings)
    return settings

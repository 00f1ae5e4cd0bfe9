"""Vanilla Policy Gradient (REINFORCE with a learned baseline; thesis §3.2.1, Algorithm 2).

One iteration of Algorithm 2 on a batch of ``n_envs * n_steps`` env steps:

* line 2: collect the batch with the current stochastic policy pi_theta;
* line 3: the discounted reward-to-go R_t (``advantage="reward_to_go"``), or its lower-variance
  GAE(lambda) refinement (``advantage="gae"``, the default; lambda = 1 is exactly R_t - b(s_t));
* line 4: advantages A_t = R_t - b_phi(s_t), with the value network as the state-dependent baseline
  (``baseline=False`` drops it: A_t = R_t, the plain likelihood-ratio estimator of Eq. 3.14 with b = 0);
* line 5-6: one gradient ascent step on E[log pi_theta(a_t|s_t) A_t] (we descend on its negative,
  with Adam instead of the fixed step alpha);
* line 7: fit b_phi to R_t by a few epochs of squared-error regression.

The thesis's Algorithm 2 averages over the m trajectories (1/m sum_i sum_t). We average over all
time steps in the batch instead (as Spinning Up does), so that the step size does not depend on
episode lengths; the direction is the same.
"""

from __future__ import annotations

import time
from typing import Sequence

import numpy as np
import torch

from irl_course.deep.distributions import make_critic, make_policy
from irl_course.deep.pg_common import (
    Collector,
    Evaluator,
    PolicyGradientResult,
    finish_history,
    fit_value_function,
    frozen_policy,
    make_adam,
    make_policy_fn,
    make_vector_env,
)
from irl_course.utils.device import resolve_device
from irl_course.utils.envs import training_eval_seed
from irl_course.utils.progress import progress as progress_bar
from irl_course.utils.validation import check_gamma, check_nonneg, check_positive, check_positive_int, check_probability


def vpg(env, *, total_steps: int, seed: int = 0, n_envs: int = 8, n_steps: int = 128, gamma: float = 0.99,
        advantage: str = "gae", gae_lambda: float = 0.95, baseline: bool = True, pi_lr: float = 3e-3,
        vf_lr: float = 1e-3, vf_epochs: int = 10, vf_batch_size: int = 256, ent_coef: float = 0.0,
        normalize_advantages: bool = True, normalize_obs: bool = False, normalize_reward: bool = False,
        hidden: Sequence[int] = (64, 64), activation: str = "tanh", log_std_init: float = 0.0,
        eval_env=None, eval_every: int = 0, eval_episodes: int = 10, eval_seed: int | None = None,
        progress: bool | None = None,
        device="auto") -> PolicyGradientResult:
    """Train VPG (Algorithm 2) on ``env`` for ``total_steps`` env steps; see the module docstring.

    ``eval_every > 0``: deterministic evaluations as in :func:`~irl_course.deep.ppo.ppo`; ``result.best_policy``
    is the policy at the best of them.
    """
    check_positive_int(total_steps=total_steps, n_envs=n_envs, n_steps=n_steps, vf_epochs=vf_epochs,
                       vf_batch_size=vf_batch_size)
    check_positive(pi_lr=pi_lr, vf_lr=vf_lr), check_gamma(gamma), check_probability(gae_lambda=gae_lambda)
    check_nonneg(ent_coef=ent_coef)
    if advantage not in ("gae", "reward_to_go"):
        raise ValueError(f"advantage must be 'gae' or 'reward_to_go', got {advantage!r}")
    if not baseline and advantage != "reward_to_go":
        raise ValueError("baseline=False weights log-probabilities by the reward-to-go itself: use "
                         "advantage='reward_to_go' (GAE's returns are built from the critic, a baseline in disguise)")
    device = resolve_device(device)
    torch.manual_seed(seed)
    envs = make_vector_env(env, n_envs, algorithm="vpg")
    actor = make_policy(envs.single_observation_space, envs.single_action_space, hidden, activation=activation,
                        log_std_init=log_std_init, algorithm="vpg").to(device)
    critic = make_critic(envs.single_observation_space.shape[0], hidden, activation=activation).to(device)
    pi_optimizer, vf_optimizer = make_adam(actor.parameters(), pi_lr), make_adam(critic.parameters(), vf_lr)
    collector = Collector(envs, n_steps, seed=seed, device=device, normalize_obs=normalize_obs,
                          normalize_reward=normalize_reward, gamma=gamma)
    policy = make_policy_fn(actor, collector.obs_normalizer, device)
    evaluator = Evaluator(eval_env, env, eval_every, eval_episodes, training_eval_seed(seed, eval_seed),  # keeps best
                          snapshot=lambda: frozen_policy(actor, collector.obs_normalizer, device), batched=True)
    generator = torch.Generator().manual_seed(seed)

    n_iters = max(1, int(np.ceil(total_steps / (n_envs * n_steps))))
    logs = {k: [] for k in ("steps", "policy_loss", "value_loss", "entropy", "approx_kl", "grad_norm")}
    start, cpu_start = time.perf_counter(), time.process_time()
    for _ in progress_bar(range(n_iters), desc="VPG", disable=None if progress is None else not progress):
        buf = collector.collect(actor, critic)                                          # line 2
        buf.finish(collector.last_values, gamma=gamma, lam=gae_lambda if advantage == "gae" else 1.0,
                   estimator=advantage)                                                 # lines 3-4
        data = buf.tensors(device)
        adv = data["advantages"] if baseline else data["returns"]  # no baseline: A_t = R_t
        if normalize_advantages:  # without a baseline only rescale: centring would subtract mean(R), a baseline
            adv = (adv - adv.mean()) / (adv.std() + 1e-8) if baseline else adv / (adv.std() + 1e-8)

        dist = actor(data["obs"])                                                       # line 5
        log_probs = dist.log_prob(data["actions"])
        entropy = dist.entropy().mean()
        policy_loss = -(log_probs * adv).mean() - ent_coef * entropy
        pi_optimizer.zero_grad(set_to_none=True)
        policy_loss.backward()
        grad_norm = torch.sqrt(sum((p.grad**2).sum() for p in actor.parameters()))
        pi_optimizer.step()                                                             # line 6

        value_loss = fit_value_function(critic, vf_optimizer, data["obs"], data["returns"],  # line 7
                                        epochs=vf_epochs, batch_size=vf_batch_size, generator=generator)
        with torch.no_grad():
            approx_kl = float((log_probs - actor(data["obs"]).log_prob(data["actions"])).mean())
        logs["steps"].append(collector.total_steps)
        logs["policy_loss"].append(float(policy_loss.detach()))
        logs["value_loss"].append(value_loss)
        logs["entropy"].append(float(entropy.detach()))
        logs["approx_kl"].append(approx_kl)
        logs["grad_norm"].append(float(grad_norm))
        evaluator.maybe(collector.total_steps, policy)
    train_seconds = time.perf_counter() - start - evaluator.seconds  # evaluation time is not training time
    cpu_seconds = time.process_time() - cpu_start - evaluator.cpu_seconds
    evaluator.maybe(collector.total_steps, policy, force=True)  # always judge the final policy too
    envs.close()
    return PolicyGradientResult(policy=policy, actor=actor, critic=critic, obs_normalizer=collector.obs_normalizer,
                                history=finish_history(logs, collector, evaluator), train_seconds=train_seconds,
                                cpu_seconds=cpu_seconds, eval_cpu_seconds=evaluator.cpu_seconds,
                                env_steps=collector.total_steps, best_policy=evaluator.best_policy,
                                algorithm="VPG")

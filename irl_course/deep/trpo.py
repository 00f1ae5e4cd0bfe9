"""Trust Region Policy Optimisation (Schulman et al. 2015; thesis §3.2.2, Eq. 3.17-3.18).

TRPO maximises the importance-sampled surrogate L(theta) = E[pi_theta(a|s) / pi_old(a|s) A] (Eq. 3.17)
subject to the average KL(pi_old || pi_theta) <= delta (Eq. 3.18). Near theta_old, L is linear (its
gradient g is the policy gradient) and the KL is quadratic, 1/2 d^T F d with F the Fisher information
matrix (the Hessian of the KL). The step that maximises g^T d subject to 1/2 d^T F d <= delta is

    d = sqrt(2 delta / (x^T F x)) x,   x = F^{-1} g.

F is never formed: :func:`fisher_vector_product` computes F v by differentiating (grad KL) . v, and
:func:`conjugate_gradient` solves F x = g with a handful of such products. Because the quadratic model
is only a model, :func:`trpo_step` then backtracks (d, d/2, d/4, ...) until the measured KL is within
delta and the measured surrogate has improved; if no fraction works, the policy is left unchanged.
The value function is fitted separately by Adam on squared error (as in VPG).
"""

from __future__ import annotations

import time
from typing import Callable, Sequence

import numpy as np
import torch
from torch import nn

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
    trainer_settings,
)
from irl_course.utils.device import resolve_device
from irl_course.utils.envs import training_eval_seed
from irl_course.utils.progress import progress as progress_bar
from irl_course.utils.validation import check_gamma, check_nonneg, check_positive, check_positive_int, check_probability


def conjugate_gradient(Avp: Callable[[torch.Tensor], torch.Tensor], b: torch.Tensor, *, iters: int = 10,
                       tol: float = 1e-10) -> torch.Tensor:
    """Solve A x = b for symmetric positive-definite A given only v -> A v (Hestenes & Stiefel 1952).

    Works on torch tensors or numpy arrays. Exact in at most ``len(b)`` iterations (in exact arithmetic);
    TRPO stops after ``iters`` (10), which is enough for a good step direction.
    """
    x = b * 0.0
    r = b.clone() if hasattr(b, "clone") else b.copy()  # residual b - A x, with x = 0
    p = r.clone() if hasattr(r, "clone") else r.copy()  # search direction
    rr = float((r * r).sum())
    for _ in range(iters):
        if rr < tol:
            break
        Ap = Avp(p)
        alpha = rr / float((p * Ap).sum())  # exact line search along p
        x = x + alpha * p
        r = r - alpha * Ap
        rr_new = float((r * r).sum())
        p = r + (rr_new / rr) * p  # next direction, A-conjugate to the previous ones
        rr = rr_new
    return x


def flat_params(module: nn.Module) -> torch.Tensor:
    return torch.cat([p.data.reshape(-1) for p in module.parameters()])


def set_flat_params(module: nn.Module, flat: torch.Tensor) -> None:
    i = 0
    for p in module.parameters():
        p.data.copy_(flat[i:i + p.numel()].view_as(p))
        i += p.numel()


def fisher_vector_product(actor: nn.Module, obs: torch.Tensor, v: torch.Tensor, *, damping: float) -> torch.Tensor:
    """(F + damping I) v, with F the Hessian of mean KL(pi_old || pi_theta) at theta = theta_old."""
    dist = actor(obs)
    kl = dist.detach().kl(dist).mean()  # zero, with zero gradient, but its Hessian is F
    grads = torch.autograd.grad(kl, list(actor.parameters()), create_graph=True)
    flat_grad = torch.cat([g.reshape(-1) for g in grads])
    hvp = torch.autograd.grad(flat_grad @ v, list(actor.parameters()))
    return torch.cat([h.reshape(-1) for h in hvp]) + damping * v


def trpo_step(actor: nn.Module, obs: torch.Tensor, actions: torch.Tensor, advantages: torch.Tensor,
              old_log_probs: torch.Tensor, *, max_kl: float, cg_iters: int = 10, damping: float = 0.1,
              backtrack_iters: int = 10, backtrack_coef: float = 0.5) -> dict[str, float]:
    """One TRPO policy update in place; returns ``kl``, ``improvement``, ``accepted`` and the step fraction."""
    with torch.no_grad():
        old_dist = actor(obs).detach()

    def surrogate() -> torch.Tensor:  # Eq. 3.17: E[pi_theta / pi_old * A]
        return (torch.exp(actor(obs).log_prob(actions) - old_log_probs) * advantages).mean()

    params = list(actor.parameters())
    loss = surrogate()
    g = torch.cat([t.reshape(-1) for t in torch.autograd.grad(loss, params)])
    x = conjugate_gradient(lambda v: fisher_vector_product(actor, obs, v, damping=damping), g, iters=cg_iters)
    xFx = float(x @ fisher_vector_product(actor, obs, x, damping=damping))
    full_step = np.sqrt(2 * max_kl / max(xFx, 1e-12)) * x  # the largest step the quadratic KL model allows
    expected = float(g @ full_step)

    theta_old, old_value = flat_params(actor), float(loss.detach())
    for j in range(backtrack_iters):  # backtracking line search on the real KL and surrogate
        fraction = backtrack_coef**j
        set_flat_params(actor, theta_old + fraction * full_step)
        with torch.no_grad():
            kl = float(old_dist.kl(actor(obs)).mean())
            improvement = float(surrogate()) - old_value
        if kl <= max_kl and improvement > 0:
            return {"kl": kl, "improvement": improvement, "expected_improvement": expected * fraction,
                    "accepted": 1.0, "step_fraction": fraction}
    set_flat_params(actor, theta_old)  # no acceptable step: keep the old policy
    return {"kl": 0.0, "improvement": 0.0, "expected_improvement": expected, "accepted": 0.0, "step_fraction": 0.0}


def trpo_update(actor: nn.Module, critic: nn.Module, vf_optimizer: torch.optim.Optimizer,
                data: dict[str, torch.Tensor], *, max_kl: float, cg_iters: int = 10, damping: float = 0.1,
                backtrack_iters: int = 10, vf_epochs: int = 20, vf_batch_size: int = 128,
                normalize_advantages: bool = True, generator: torch.Generator | None = None) -> dict[str, float]:
    """One TRPO iteration on a finished rollout ``data`` (:meth:`RolloutBuffer.tensors`): a :func:`trpo_step`
    on the (standardised) advantages, then ``vf_epochs`` passes of minibatch Adam fitting the critic to the
    GAE returns. Returns ``policy_loss`` (minus the surrogate's gain), ``value_loss``, ``entropy`` (of the
    new policy), ``approx_kl`` (measured KL of the step), ``improvement`` and ``step_fraction``."""
    # Schulman et al. 2015, the practical algorithm of Section 6 (one step, then the value fit)
    adv = data["advantages"]
    if normalize_advantages:
        adv = (adv - adv.mean()) / (adv.std() + 1e-8)
    info = trpo_step(actor, data["obs"], data["actions"], adv, data["log_probs"], max_kl=max_kl,
                     cg_iters=cg_iters, damping=damping, backtrack_iters=backtrack_iters)
    value_loss = fit_value_function(critic, vf_optimizer, data["obs"], data["returns"],  # to the TD(lambda) returns
                                    epochs=vf_epochs, batch_size=vf_batch_size, generator=generator)
    with torch.no_grad():
        entropy = float(actor(data["obs"]).entropy().mean())
    return {"policy_loss": -info["improvement"], "value_loss": value_loss, "entropy": entropy,
            "approx_kl": info["kl"], "improvement": info["improvement"], "step_fraction": info["step_fraction"]}


def trpo(env, *, total_steps: int, seed: int = 0, n_envs: int = 2, n_steps: int = 512, gamma: float = 0.99,
         gae_lambda: float = 0.98, max_kl: float = 0.01, cg_iters: int = 10, damping: float = 0.1,
         backtrack_iters: int = 10, vf_lr: float = 1e-3, vf_epochs: int = 20, vf_batch_size: int = 128,
         normalize_advantages: bool = True, normalize_obs: bool = False, normalize_reward: bool = False,
         hidden: Sequence[int] = (64, 64), activation: str = "tanh", log_std_init: float = 0.0,
         eval_env=None, eval_every: int = 0, eval_episodes: int = 10, eval_seed: int | None = None,
        progress: bool | None = None,
         device="auto") -> PolicyGradientResult:
    """Train TRPO on ``env`` for ``total_steps`` env steps (defaults: sb3-contrib / RL-Zoo's CartPole-v1).

    Per iteration: a rollout of ``n_envs * n_steps`` steps, GAE(lambda) advantages, one
    :func:`trpo_step` with KL bound ``max_kl``, then ``vf_epochs`` passes of Adam on the value loss.
    ``eval_every > 0``: deterministic evaluations as in :func:`~irl_course.deep.ppo.ppo`; ``result.best_policy``
    is the policy at the best of them.
    """
    check_positive_int(total_steps=total_steps)
    check_trpo_settings(n_envs=n_envs, n_steps=n_steps, gamma=gamma, gae_lambda=gae_lambda, max_kl=max_kl,
                        cg_iters=cg_iters, damping=damping, vf_lr=vf_lr, vf_epochs=vf_epochs,
                        vf_batch_size=vf_batch_size)
    device = resolve_device(device)
    torch.manual_seed(seed)
    envs = make_vector_env(env, n_envs, algorithm="trpo")
    actor = make_policy(envs.single_observation_space, envs.single_action_space, hidden, activation=activation,
                        log_std_init=log_std_init, algorithm="trpo").to(device)
    critic = make_critic(envs.single_observation_space.shape[0], hidden, activation=activation).to(device)
    vf_optimizer = make_adam(critic.parameters(), vf_lr)
    collector = Collector(envs, n_steps, seed=seed, device=device, normalize_obs=normalize_obs,
                          normalize_reward=normalize_reward, gamma=gamma)
    policy = make_policy_fn(actor, collector.obs_normalizer, device)
    evaluator = Evaluator(eval_env, env, eval_every, eval_episodes, training_eval_seed(seed, eval_seed),  # keeps best
                          snapshot=lambda: frozen_policy(actor, collector.obs_normalizer, device), batched=True)
    generator = torch.Generator().manual_seed(seed)

    n_iters = max(1, int(np.ceil(total_steps / (n_envs * n_steps))))
    logs = {k: [] for k in ("steps", "policy_loss", "value_loss", "entropy", "approx_kl", "improvement",
                            "step_fraction")}
    start, cpu_start = time.perf_counter(), time.process_time()
    for _ in progress_bar(range(n_iters), desc="TRPO", disable=None if progress is None else not progress):
        buf = collector.collect(actor, critic)
        buf.finish(collector.last_values, gamma=gamma, lam=gae_lambda)
        data = buf.tensors(device)
        info = trpo_update(actor, critic, vf_optimizer, data, max_kl=max_kl, cg_iters=cg_iters, damping=damping,
                           backtrack_iters=backtrack_iters, vf_epochs=vf_epochs, vf_batch_size=vf_batch_size,
                           normalize_advantages=normalize_advantages, generator=generator)
        logs["steps"].append(collector.total_steps)
        for key in ("policy_loss", "value_loss", "entropy", "approx_kl", "improvement", "step_fraction"):
            logs[key].append(info[key])
        evaluator.maybe(collector.total_steps, policy)
    train_seconds = time.perf_counter() - start - evaluator.seconds  # evaluation time is not training time
    cpu_seconds = time.process_time() - cpu_start - evaluator.cpu_seconds
    evaluator.maybe(collector.total_steps, policy, force=True)  # always judge the final policy too
    envs.close()
    return PolicyGradientResult(policy=policy, actor=actor, critic=critic, obs_normalizer=collector.obs_normalizer,
                                history=finish_history(logs, collector, evaluator), train_seconds=train_seconds,
                                cpu_seconds=cpu_seconds, eval_cpu_seconds=evaluator.cpu_seconds,
                                env_steps=collector.total_steps, best_policy=evaluator.best_policy,
                                algorithm="TRPO")


def check_trpo_settings(*, n_envs, n_steps, gamma, gae_lambda, max_kl, cg_iters, damping, vf_lr, vf_epochs,
                        vf_batch_size, **_other) -> None:
    """The checks trpo() makes on its settings; a ``ValueError`` names the first bad one."""
    check_positive_int(n_envs=n_envs, n_steps=n_steps, cg_iters=cg_iters, vf_epochs=vf_epochs,
                       vf_batch_size=vf_batch_size)
    check_positive(max_kl=max_kl, vf_lr=vf_lr), check_gamma(gamma), check_probability(gae_lambda=gae_lambda)
    check_nonneg(damping=damping)


def trpo_settings(**overrides) -> dict:
    """trpo()'s settings (every keyword but the run's: env, total_steps, seed, evaluation, progress, device) at
    trpo()'s defaults, with ``overrides`` applied and checked. gail(policy_optimizer="trpo") builds on these."""
    settings = trainer_settings(trpo, overrides, name="TRPO")
    check_trpo_settings(**settings)
    return settings

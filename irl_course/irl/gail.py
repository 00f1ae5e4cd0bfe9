"""Generative Adversarial Imitation Learning (GAIL; Ho & Ermon 2016; thesis §3.4.3 and §8.3).

GAIL plays a two-player game. A discriminator D_w(s, a) in (0, 1) learns to tell expert pairs (label 1)
from the policy's pairs (label 0) by logistic regression,

    max_w  E_expert[log D_w(s, a)] + E_pi[log(1 - D_w(s, a))],                       (GAN objective)

and the policy maximises a reward built from D with any RL algorithm; here PPO-clip (thesis Eq. 3.19).
One iteration, alternating:

1. play pi for ``n_steps`` steps in ``n_envs`` env copies (the env's own reward is only *recorded*);
2. take ``d_steps`` Adam steps on the discriminator loss (optionally with a gradient penalty);
3. replace the rewards of the rollout by r(s, a) from the updated D, then the usual PPO update.

The reward from D. With D = sigmoid(logit):

* ``"gail"``: r = -log(1 - D) = softplus(logit) > 0 (the default; Ho & Ermon / Kostrikov et al.).
  Always positive, so it is a *survival bonus* in envs that end on failure: being alive pays.
* ``"log_d"``: r = log D = -softplus(-logit) < 0. Always negative: it pays to end episodes early.
* ``"airl"``: r = log D - log(1 - D) = logit (as in AIRL, Fu et al. 2018). Unbiased in sign; at the
  optimum it recovers log(p_expert / p_pi).

The sign biases only matter when episode lengths vary: use :class:`~irl_course.irl.wrappers.FixedHorizon`
to measure what the discriminator itself has learned. ``train_discriminator=False`` is the control
experiment: the reward from an untrained, frozen D.

Discrete actions enter D one-hot; continuous actions as they are sent to the env (clipped to the bounds).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np
import torch
from torch import nn

from irl_course.deep.distributions import make_critic, make_policy
from irl_course.deep.nets import mlp
from irl_course.deep.pg_common import (
    Collector,
    check_positive,
    make_adam,
    make_policy_fn,
    make_vector_env,
)
from irl_course.deep.ppo import ppo_clip_loss
from irl_course.irl.bc import check_spaces, state_action_pairs
from irl_course.irl.demonstrations import Trajectories
from irl_course.utils.device import resolve_device
from irl_course.utils.envs import make_env
from irl_course.utils.progress import progress as progress_bar

REWARDS = ("gail", "log_d", "airl")


@dataclass
class GAILResult:
    """``policy(obs, deterministic=True) -> action``; ``discriminator(x)`` gives logits of D for x = [s, a]."""

    policy: Callable
    actor: nn.Module
    critic: nn.Module
    discriminator: nn.Module
    history: dict[str, np.ndarray] = field(default_factory=dict)
    train_seconds: float = 0.0
    env_steps: int = 0


def discriminator_input(obs: np.ndarray | torch.Tensor, actions, action_space: gym.Space) -> torch.Tensor:
    """x = [s, one_hot(a)] for Discrete actions, [s, a] for Box actions, as float32."""
    obs = torch.as_tensor(np.array(obs, dtype=np.float32))
    if isinstance(action_space, gym.spaces.Discrete):
        a = torch.as_tensor(np.array(actions, dtype=np.int64) - int(action_space.start))
        a = nn.functional.one_hot(a, int(action_space.n)).float()
    else:
        a = torch.as_tensor(np.array(actions, dtype=np.float32)).reshape(len(obs), -1)
    return torch.cat([obs.reshape(len(obs), -1), a], dim=1)


def discriminator_loss(expert_logits: torch.Tensor, policy_logits: torch.Tensor) -> torch.Tensor:
    """Binary cross-entropy with expert label 1, policy label 0: minus the GAN objective above."""
    bce = nn.functional.binary_cross_entropy_with_logits
    return bce(expert_logits, torch.ones_like(expert_logits)) + bce(policy_logits, torch.zeros_like(policy_logits))


def gradient_penalty(discriminator: nn.Module, x_expert: torch.Tensor, x_policy: torch.Tensor,
                     generator: torch.Generator) -> torch.Tensor:
    """E[(||grad_x D(x_hat)||_2 - 1)^2] on random interpolates x_hat of expert and policy inputs (WGAN-GP)."""
    eps = torch.rand(len(x_expert), 1, generator=generator)
    x_hat = (eps * x_expert + (1 - eps) * x_policy).requires_grad_(True)
    grad, = torch.autograd.grad(discriminator(x_hat).sum(), x_hat, create_graph=True)
    return ((grad.norm(dim=1) - 1.0) ** 2).mean()


def reward_from_logits(logits: torch.Tensor | np.ndarray, kind: str = "gail") -> torch.Tensor:
    """The policy's reward from D = sigmoid(logits): see the module docstring for the three ``kind``s."""
    logits = torch.as_tensor(logits, dtype=torch.float32)
    if kind == "gail":
        return nn.functional.softplus(logits)       # -log(1 - sigmoid(l)) = log(1 + e^l)
    if kind == "log_d":
        return -nn.functional.softplus(-logits)     # log sigmoid(l)
    if kind == "airl":
        return logits                               # log D - log(1 - D)
    raise ValueError(f"reward must be one of {REWARDS}, got {kind!r}")


def gail(env, expert: Trajectories, *, total_steps: int, seed: int = 0, policy_optimizer: str = "ppo",
         reward: str = "gail", train_discriminator: bool = True, d_hidden: Sequence[int] = (64, 64),
         d_lr: float = 1e-3, d_steps: int = 5, d_batch_size: int = 256, grad_penalty: float = 0.0,
         n_envs: int = 8, n_steps: int = 64, batch_size: int = 256, n_epochs: int = 10, gamma: float = 0.99,
         gae_lambda: float = 0.95, clip: float = 0.2, lr: float = 3e-4, vf_coef: float = 0.5,
         ent_coef: float = 0.0, max_grad_norm: float = 0.5, hidden: Sequence[int] = (64, 64),
         log_std_init: float = 0.0, progress: bool | None = None, device="auto") -> GAILResult:
    """Imitate ``expert`` in ``env`` (an id or a zero-argument factory, e.g. ``fixed_horizon("CartPole-v1", 500)``).

    ``history`` per iteration: ``steps``, ``true_return`` (mean env return of the episodes finished in the
    iteration, NaN if none), ``d_loss``, ``d_acc_expert``, ``d_acc_policy`` (fraction classified right,
    measured before the update), ``gail_reward`` (mean reward from D), ``policy_loss``, ``value_loss``.
    """
    if policy_optimizer != "ppo":
        raise ValueError(f"policy_optimizer must be 'ppo' (the only one implemented), got {policy_optimizer!r}")
    if reward not in REWARDS:
        raise ValueError(f"reward must be one of {REWARDS}, got {reward!r}")
    check_positive(total_steps=total_steps, n_envs=n_envs, n_steps=n_steps, batch_size=batch_size,
                   n_epochs=n_epochs, lr=lr, d_lr=d_lr, d_steps=d_steps, d_batch_size=d_batch_size)
    if grad_penalty < 0:
        raise ValueError(f"grad_penalty must be >= 0, got {grad_penalty}")
    device = resolve_device(device)
    torch.manual_seed(seed)
    generator = torch.Generator().manual_seed(seed)
    envs = make_vector_env(env, n_envs, algorithm="gail")
    act_space = envs.single_action_space
    exp_obs, exp_act = state_action_pairs(expert)
    check_spaces(exp_obs, exp_act, envs.envs[0] if hasattr(envs, "envs") else make_env(env))
    x_expert_all = discriminator_input(exp_obs, exp_act, act_space)

    actor = make_policy(envs.single_observation_space, act_space, hidden, log_std_init=log_std_init,
                        algorithm="gail").to(device)
    critic = make_critic(envs.single_observation_space.shape[0], hidden).to(device)
    params = [*actor.parameters(), *critic.parameters()]
    optimizer = make_adam(params, lr)
    discriminator = mlp(x_expert_all.shape[1], 1, d_hidden)  # outputs the logit of D(s, a)
    d_optimizer = torch.optim.Adam(discriminator.parameters(), lr=d_lr)
    collector = Collector(envs, n_steps, seed=seed, device=device, gamma=gamma)
    policy = make_policy_fn(actor, None, device)

    def d_logits(x: torch.Tensor) -> torch.Tensor:
        return discriminator(x).squeeze(-1)

    n_iters = max(1, int(np.ceil(total_steps / (n_envs * n_steps))))
    logs = {k: [] for k in ("steps", "true_return", "d_loss", "d_acc_expert", "d_acc_policy", "gail_reward",
                            "policy_loss", "value_loss")}
    start = time.perf_counter()
    for _ in progress_bar(range(n_iters), desc="GAIL", disable=None if progress is None else not progress):
        n_episodes_before = len(collector.ep_returns)
        buf = collector.collect(actor, critic)                                    # step 1: rollout
        valid = buf.valid.reshape(-1)
        env_actions = actor.to_env(buf.actions.reshape(-1, *buf.actions.shape[2:]))
        x_all = discriminator_input(buf.obs.reshape(-1, buf.obs.shape[-1]), env_actions, act_space)
        x_policy = x_all[torch.as_tensor(valid)]

        with torch.no_grad():  # accuracy of D before this update (threshold D = 1/2, i.e. logit 0)
            idx = torch.randint(len(x_expert_all), (len(x_policy),), generator=generator)
            acc_e = (d_logits(x_expert_all[idx]) > 0).float().mean().item()
            acc_p = (d_logits(x_policy) < 0).float().mean().item()
        d_loss_value = float("nan")
        if train_discriminator:                                                   # step 2: update D
            for _ in range(d_steps):
                pi_idx = torch.randint(len(x_policy), (d_batch_size,), generator=generator)
                ex_idx = torch.randint(len(x_expert_all), (d_batch_size,), generator=generator)
                xe, xp = x_expert_all[ex_idx], x_policy[pi_idx]
                d_loss = discriminator_loss(d_logits(xe), d_logits(xp))
                if grad_penalty:
                    d_loss = d_loss + grad_penalty * gradient_penalty(discriminator, xe, xp, generator)
                d_optimizer.zero_grad(set_to_none=True)
                d_loss.backward()
                d_optimizer.step()
                d_loss_value = d_loss.item()

        with torch.no_grad():                                                     # step 3: reward from D
            r = reward_from_logits(d_logits(x_all), reward).numpy().reshape(buf.rewards.shape)
        buf.rewards[:] = np.where(buf.valid, r, 0.0)
        buf.finish(collector.last_values, gamma=gamma, lam=gae_lambda)
        data = buf.tensors(device)
        n = data["obs"].shape[0]
        stats = []
        for _ in range(n_epochs):                                                 # PPO-clip (Eq. 3.19)
            order = torch.randperm(n, generator=generator).to(device)
            for lo in range(0, n, batch_size):
                i = order[lo:lo + batch_size]
                adv = data["advantages"][i]
                adv = (adv - adv.mean()) / (adv.std() + 1e-8) if len(i) > 1 else adv
                dist = actor(data["obs"][i])
                policy_loss, _ = ppo_clip_loss(dist.log_prob(data["actions"][i]), data["log_probs"][i], adv, clip)
                value_loss = ((critic(data["obs"][i]).squeeze(-1) - data["returns"][i]) ** 2).mean()
                loss = policy_loss + vf_coef * value_loss
                if ent_coef:
                    loss = loss - ent_coef * dist.entropy().mean()
                optimizer.zero_grad(set_to_none=True)
                loss.backward()
                nn.utils.clip_grad_norm_(params, max_grad_norm)
                optimizer.step()
                stats.append((policy_loss.item(), value_loss.item()))

        finished = collector.ep_returns[n_episodes_before:]
        logs["steps"].append(collector.total_steps)
        logs["true_return"].append(float(np.mean(finished)) if finished else float("nan"))
        logs["d_loss"].append(d_loss_value)
        logs["d_acc_expert"].append(acc_e)
        logs["d_acc_policy"].append(acc_p)
        logs["gail_reward"].append(float(r[buf.valid].mean()))
        pl, vl = np.mean(stats, axis=0)
        logs["policy_loss"].append(float(pl))
        logs["value_loss"].append(float(vl))
    train_seconds = time.perf_counter() - start
    envs.close()
    history = {k: np.asarray(v, dtype=np.float64) for k, v in logs.items()}
    history["episode_steps"] = np.asarray(collector.ep_steps, dtype=np.int64)
    history["episode_returns"] = np.asarray(collector.ep_returns, dtype=np.float64)
    return GAILResult(policy=policy, actor=actor, critic=critic, discriminator=discriminator, history=history,
                      train_seconds=train_seconds, env_steps=collector.total_steps)

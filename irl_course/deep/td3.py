"""Twin Delayed DDPG (TD3; Fujimoto et al. 2018): DDPG with three fixes for Q overestimation.

Not in the thesis; a small extension of :mod:`irl_course.deep.ddpg` (read that first). Changes to
Algorithm 3:

1. **Twin critics** (line 9): ``y = r + gamma (1 - terminated) min_k Q'_k(s', a')``, the smaller of two
   target critics, which counters the upward bias of maximising a noisy critic.
2. **Target policy smoothing** (line 9): ``a' = clip(mu'(s') + clip(eps, -c, c), low, high)``,
   ``eps ~ N(0, sigma_target^2)``, so the target does not exploit narrow peaks of Q'.
3. **Delayed updates** (lines 11-12): the actor and all targets are updated only every
   ``policy_delay`` critic steps; the actor follows ``Q_1`` only.
"""

from __future__ import annotations

import copy
from typing import Sequence

import numpy as np
import torch

from irl_course.deep.actor_critic_nets import DeterministicActor, EnsembleQ, freeze
from irl_course.deep.buffers import ReplayBuffer
from irl_course.deep.nets import make_adam, polyak_update
from irl_course.deep.off_policy import ACResult, check_box_env, run_off_policy, to_tensors
from irl_course.deep.noise import make_noise
from irl_course.utils.device import resolve_device
from irl_course.utils.envs import make_env
from irl_course.utils.validation import check_gamma, check_nonneg, check_nonneg_int, check_positive, check_positive_int, check_probability


def td3(env, *, total_steps: int = 15_000, seed: int = 0, hidden: Sequence[int] = (256, 256),
        activation: str = "relu", lr: float = 1e-3, gamma: float = 0.98, tau: float = 0.005,
        batch_size: int = 256, buffer_size: int = 100_000, learning_starts: int = 1_000,
        noise: str = "gaussian", noise_sigma: float = 0.1, target_noise: float = 0.2, target_noise_clip: float = 0.5,
        policy_delay: int = 2, eval_every: int = 1_000, eval_episodes: int = 10, eval_info: Sequence[str] = (),
        eval_at_start: bool = False, eval_seed: int | None = None, log_every: int = 100, train_every: int = 1,
        device="auto", progress: bool | None = None) -> ACResult:
    """Train TD3 on ``env``; noises are in units of the action box's half-width, and ``eval_info`` /
    ``eval_at_start`` / ``eval_seed``, the start of the updates
    (:func:`~irl_course.deep.off_policy.update_due`) and ``train_every`` work as in
    :func:`ddpg` (``policy_delay`` counts gradient steps, not env steps)."""
    check_positive_int(total_steps=total_steps, batch_size=batch_size, buffer_size=buffer_size,
                       policy_delay=policy_delay, train_every=train_every)
    check_nonneg_int(learning_starts=learning_starts, eval_every=eval_every, eval_episodes=eval_episodes)
    check_gamma(gamma), check_probability(tau=tau), check_positive(lr=lr)
    check_nonneg(noise_sigma=noise_sigma, target_noise=target_noise, target_noise_clip=target_noise_clip)
    env = make_env(env)
    obs_dim, act_dim, low, high = check_box_env(env, "td3")
    device = resolve_device(device)
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)

    actor = DeterministicActor(obs_dim, low, high, hidden, activation).to(device)
    critic = EnsembleQ(obs_dim, act_dim, hidden, 2, activation).to(device)
    actor_targ, critic_targ = copy.deepcopy(actor), copy.deepcopy(critic)
    freeze(actor_targ), freeze(critic_targ)
    actor_opt, critic_opt = make_adam(actor.parameters(), lr), make_adam(critic.parameters(), lr)
    buffer = ReplayBuffer(buffer_size, (obs_dim,), action_shape=(act_dim,), action_dtype=np.float32)
    explore = make_noise(noise, (act_dim,), sigma=noise_sigma, seed=seed)
    half = (high - low) / 2
    half_t = torch.as_tensor(half, dtype=torch.float32, device=device)
    low_t = torch.as_tensor(low, dtype=torch.float32, device=device)
    high_t = torch.as_tensor(high, dtype=torch.float32, device=device)
    state = {"updates": 0, "actor_loss": torch.zeros(())}

    def update():
        batch = to_tensors(buffer.sample(batch_size, rng), device)
        state["updates"] += 1
        critic_loss, actor_loss = td3_update(
            actor, critic, actor_targ, critic_targ, actor_opt, critic_opt, batch, gamma=gamma, tau=tau,
            target_noise=target_noise, target_noise_clip=target_noise_clip, half=half_t, low=low_t, high=high_t,
            update_actor=state["updates"] % policy_delay == 0)
        if actor_loss is not None:
            state["actor_loss"] = actor_loss
        return critic_loss, state["actor_loss"]

    @torch.no_grad()
    def act(obs: np.ndarray) -> np.ndarray:
        a = actor(torch.from_numpy(obs).to(device)).cpu().numpy()
        return np.clip(a + half * explore(), low, high).astype(np.float32)

    return run_off_policy(
        "TD3", env, seed=seed, total_steps=total_steps, learning_starts=learning_starts, buffer=buffer, act=act,
        update=update, on_reset=explore.reset, actor=actor, critic=critic, batch_size=batch_size,
        eval_every=eval_every,
        eval_episodes=eval_episodes, eval_info=eval_info, eval_at_start=eval_at_start, eval_seed=eval_seed,
        log_every=log_every, train_every=train_every,
        device=device, progress=progress,
        config=dict(hidden=tuple(hidden), activation=activation, lr=lr, gamma=gamma, tau=tau, batch_size=batch_size,
                    learning_starts=learning_starts, noise=noise, noise_sigma=noise_sigma, target_noise=target_noise,
                    target_noise_clip=target_noise_clip, policy_delay=policy_delay, updates_per_step=1 / train_every),
        extra={"actor_target": actor_targ, "critic_target": critic_targ})


def td3_update(actor, critic, actor_targ, critic_targ, actor_opt, critic_opt, batch, *, gamma: float, tau: float,
               target_noise: float, target_noise_clip: float, half: torch.Tensor, low: torch.Tensor,
               high: torch.Tensor, update_actor: bool) -> tuple[torch.Tensor, torch.Tensor | None]:
    """One TD3 update on a minibatch ``(obs, actions, rewards, next_obs, 1 - terminated)``.

    The twin critics always take a step; with ``update_actor`` (every ``policy_delay``-th call in
    :func:`td3`) the actor follows ``Q_1`` and all target networks move towards the online ones.
    ``half``, ``low`` and ``high`` describe the action box as tensors; ``target_noise`` and
    ``target_noise_clip`` are in half-widths. Returns the detached critic loss and actor loss
    (None when the actor was not updated).
    """
    o, a, r, o2, not_done = batch
    # Fujimoto et al. 2018, Algorithm 1: y = r + gamma (1 - terminated) min_k Q'_k(s', clip(mu'(s') + eps))
    with torch.no_grad():
        eps = (torch.randn_like(a) * target_noise).clamp(-target_noise_clip, target_noise_clip)
        a2 = torch.max(torch.min(actor_targ(o2) + half * eps, high), low)                  # fix 2
        y = r + gamma * not_done * critic_targ(o2, a2).min(0).values                       # fix 1
    critic_loss = ((critic(o, a) - y) ** 2).mean(1).sum()
    critic_opt.zero_grad(set_to_none=True)
    critic_loss.backward()
    critic_opt.step()
    if not update_actor:                                                                    # fix 3
        return critic_loss.detach(), None
    freeze(critic)
    actor_loss = -critic(o, actor(o))[0].mean()
    actor_opt.zero_grad(set_to_none=True)
    actor_loss.backward()
    actor_opt.step()
    freeze(critic, False)
    polyak_update(critic_targ, critic, tau)
    polyak_update(actor_targ, actor, tau)
    return critic_loss.detach(), actor_loss.detach()

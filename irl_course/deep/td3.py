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
import time
from typing import Sequence

import numpy as np
import torch

from irl_course.deep.actor_critic_nets import DeterministicActor, EnsembleQ, freeze
from irl_course.deep.buffers import ReplayBuffer
from irl_course.deep.nets import make_adam, polyak_update
from irl_course.deep.noise import make_noise
from irl_course.deep.off_policy import (
    LOG_KEYS,
    ACResult,
    Evaluations,
    check_box_env,
    check_off_policy_run,
    off_policy_result,
    to_tensors,
    update_due,
)
from irl_course.utils.device import resolve_device
from irl_course.utils.envs import make_env
from irl_course.utils.progress import progress as progress_bar
from irl_course.utils.validation import (
    check_gamma,
    check_nonneg,
    check_nonneg_int,
    check_positive,
    check_positive_int,
    check_probability,
)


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
    check_off_policy_run(total_steps=total_steps, learning_starts=learning_starts, batch_size=batch_size,
                         buffer_size=buffer_size, eval_every=eval_every, eval_episodes=eval_episodes,
                         eval_at_start=eval_at_start, log_every=log_every, train_every=train_every)
    device = resolve_device(device)
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)

    # The networks: actor mu(s), twin critics Q_1, Q_2 (one EnsembleQ), and their targets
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

    # The loop of DDPG's Algorithm 3 with TD3's update (Fujimoto et al. 2018, Algorithm 1)
    env.action_space.seed(seed)
    obs, _ = env.reset(seed=seed)
    obs = np.asarray(obs, dtype=np.float32)
    explore.reset()
    evaluations = Evaluations(env, every=eval_every, episodes=eval_episodes, total_steps=total_steps, seed=seed,
                              eval_seed=eval_seed, info_keys=eval_info, device=device)
    episode_steps, episode_returns, ep_ret = [], [], 0.0
    logs: dict[str, list] = {k: [] for k in LOG_KEYS}
    updates, actor_loss = 0, torch.zeros(())          # the actor's last loss, logged between its updates
    bar = progress_bar(total=total_steps, desc="TD3", disable=None if progress is None else not progress)
    start, cpu_start = time.perf_counter(), time.process_time()
    try:
        if eval_at_start:
            evaluations.run(0, actor)
        for t in range(1, total_steps + 1):
            if t <= learning_starts:                      # fill the buffer with uniform random actions first
                a = env.action_space.sample()
            else:                                         # then mu(s) plus exploration noise, inside the box
                with torch.inference_mode():
                    a = actor(torch.from_numpy(obs).to(device)).cpu().numpy()
                a = np.clip(a + half * explore(), low, high).astype(np.float32)
            next_obs, r, terminated, truncated, _ = env.step(a)
            next_obs = np.asarray(next_obs, dtype=np.float32)
            buffer.add(obs, a, r, next_obs, terminated)   # terminated only: a time limit still bootstraps
            ep_ret += float(r)
            if terminated or truncated:
                episode_steps.append(t), episode_returns.append(ep_ret)
                bar.set_postfix(ret=ep_ret)
                obs, _ = env.reset()
                obs, ep_ret = np.asarray(obs, dtype=np.float32), 0.0
                explore.reset()
            else:
                obs = next_obs

            if update_due(t, len(buffer), learning_starts=learning_starts, batch_size=batch_size,
                          train_every=train_every):
                updates += 1
                critic_loss, new_actor_loss = td3_update(
                    actor, critic, actor_targ, critic_targ, actor_opt, critic_opt,
                    to_tensors(buffer.sample(batch_size, rng), device), gamma=gamma, tau=tau,
                    target_noise=target_noise, target_noise_clip=target_noise_clip, half=half_t, low=low_t,
                    high=high_t, update_actor=updates % policy_delay == 0)                    # fix 3
                if new_actor_loss is not None:
                    actor_loss = new_actor_loss
                if t % log_every == 0:
                    for k, v in zip(LOG_KEYS, (t, critic_loss.item(), actor_loss.item(), 0.0, float("nan"))):
                        logs[k].append(v)
            if evaluations.due(t):
                evaluations.run(t, actor)
            bar.update(1)
    finally:
        train_seconds = time.perf_counter() - start - evaluations.wall       # evaluations are not training
        cpu_seconds = time.process_time() - cpu_start - evaluations.cpu
        bar.close()
        evaluations.close()
    return off_policy_result(
        "TD3", actor=actor, critic=critic, episode_steps=episode_steps, episode_returns=episode_returns, logs=logs,
        evaluations=evaluations, train_seconds=train_seconds, cpu_seconds=cpu_seconds, total_steps=total_steps,
        device=device, extra={"actor_target": actor_targ, "critic_target": critic_targ},
        config=dict(hidden=tuple(hidden), activation=activation, lr=lr, gamma=gamma, tau=tau, batch_size=batch_size,
                    learning_starts=learning_starts, noise=noise, noise_sigma=noise_sigma, target_noise=target_noise,
                    target_noise_clip=target_noise_clip, policy_delay=policy_delay, updates_per_step=1 / train_every))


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

"""Soft Actor-Critic (thesis §3.3.2, Eq. 3.21-3.24; Haarnoja et al. 2018a, 2018b).

SAC maximises reward plus the policy's entropy (thesis Eq. 3.21),
``J(pi) = sum_t E[R_t + alpha H(pi(.|s_t))]``, so the policy stays as random as the rewards allow.
Its actor is a tanh-squashed Gaussian (:class:`~irl_course.deep.actor_critic_nets.SquashedGaussianActor`).

Two forms, chosen with ``variant``:

``"v1"`` (Haarnoja et al. 2018a, the form the thesis presents): a separate state-value network ``V``
and its Polyak-averaged target ``V'``, with the squared errors of

* Eq. 3.22: ``V(s) ~ min_k Q_k(s, a~) - alpha log pi(a~|s)``, ``a~ ~ pi(.|s)`` fresh from the policy,
* Eq. 3.23: ``Q_k(s, a) ~ r + gamma (1 - terminated) V'(s')``,
* Eq. 3.24: minimise ``KL(pi(.|s) || exp(Q(s, .) / alpha) / Z(s))``, i.e. ``E[alpha log pi(a~|s) - Q(s, a~)]``.

The thesis's equations are written loosely: Eq. 3.22/3.23 are residuals, not objectives (the loss is
their mean square), Eq. 3.23 has the wrong sign on ``R_t`` and omits ``gamma`` and the target network,
and Eq. 3.22 uses the replayed ``a_t`` where the paper draws a fresh action from the current policy.
We implement the paper; ``alpha`` is fixed in v1 (the paper used a reward scale instead, 1/alpha).

``"v2"`` (Haarnoja et al. 2018b, the form in use today): no ``V``; twin Q-networks with target
copies, the target ``y = r + gamma (1 - terminated) (min_k Q'_k(s', a') - alpha log pi(a'|s'))``,
``a' ~ pi(.|s')``, and a learned temperature: ``alpha`` is tuned so that the policy's entropy stays near
``target_entropy`` by minimising ``-log(alpha) (log pi(a~|s) + target_entropy)``.

Both variants evaluate the twin critics as one batched module (:class:`EnsembleQ`).
"""

from __future__ import annotations

import copy
import math
import time
from typing import Sequence

import numpy as np
import torch

from irl_course.deep.actor_critic_nets import EnsembleQ, SquashedGaussianActor, ValueNet, freeze
from irl_course.deep.buffers import ReplayBuffer
from irl_course.deep.nets import gradient_step, make_adam, polyak_update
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
    check_nonneg_int,
    check_positive,
    check_positive_int,
    check_probability,
)


def default_target_entropy(low: np.ndarray, high: np.ndarray) -> float:
    """``-dim(A)`` in the normalised [-1, 1] action box (Haarnoja et al. 2018b), in env units.

    Our log-probabilities are densities of the env-scale action, which adds ``-sum log h`` to
    them (``h`` the half-widths); the heuristic target is shifted by the same amount.
    """
    half = (np.asarray(high) - np.asarray(low)) / 2
    return float(-half.size + np.log(half).sum())


def sac(env, *, total_steps: int = 10_000, seed: int = 0, variant: str = "v2",
        hidden: Sequence[int] = (256, 256), activation: str = "relu", lr: float = 1e-3,
        gamma: float = 0.99, tau: float = 0.005, batch_size: int = 256, buffer_size: int = 100_000,
        learning_starts: int = 100, alpha: float | str | None = None, target_entropy: float | None = None,
        n_critics: int = 2, eval_every: int = 1_000, eval_episodes: int = 10, eval_info: Sequence[str] = (),
        eval_at_start: bool = False, eval_seed: int | None = None, log_every: int = 100, train_every: int = 1,
        device="auto", progress: bool | None = None) -> ACResult:
    """Train SAC on ``env`` (flat Box observations, bounded Box actions).

    ``alpha``: ``"auto"`` (learned; the default of v2), or a fixed number (the default of v1 is 0.2;
    ``alpha=0`` removes the entropy term). ``n_critics`` Q-networks (2: the clipped double-Q min).
    One gradient step per env step after ``learning_starts`` uniform-random steps, once the buffer holds
    ``batch_size`` transitions (the rule of :func:`~irl_course.deep.off_policy.update_due`). ``eval_info``,
    ``eval_at_start``, ``eval_seed`` and ``train_every`` as in :func:`~irl_course.deep.ddpg.ddpg`.
    ``history.logs`` hold, every ``log_every`` env steps, the critic and actor losses, ``alpha`` and the
    policy's entropy ``-mean(log pi)`` on the last minibatch.
    """
    check_positive_int(total_steps=total_steps, batch_size=batch_size, buffer_size=buffer_size, n_critics=n_critics,
                       train_every=train_every)
    check_nonneg_int(learning_starts=learning_starts, eval_every=eval_every, eval_episodes=eval_episodes)
    check_gamma(gamma), check_probability(tau=tau), check_positive(lr=lr)
    if variant not in ("v1", "v2"):
        raise ValueError(f"variant must be 'v1' (state-value network) or 'v2' (twin Q + learned alpha), got {variant!r}")
    if alpha is None:
        alpha = "auto" if variant == "v2" else 0.2
    if not (alpha == "auto" or (isinstance(alpha, (int, float)) and alpha >= 0)):
        raise ValueError(f"alpha must be 'auto' or a non-negative number, got {alpha!r}")
    env = make_env(env)
    obs_dim, act_dim, low, high = check_box_env(env, "sac")
    check_off_policy_run(total_steps=total_steps, learning_starts=learning_starts, batch_size=batch_size,
                         buffer_size=buffer_size, eval_every=eval_every, eval_episodes=eval_episodes,
                         eval_at_start=eval_at_start, log_every=log_every, train_every=train_every)
    device = resolve_device(device)
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)

    # The networks: actor pi(a|s), the critics Q_k(s, a), and v2's target critics or v1's V(s) and V'(s)
    actor = SquashedGaussianActor(obs_dim, low, high, hidden, activation).to(device)
    critic = EnsembleQ(obs_dim, act_dim, hidden, n_critics, activation).to(device)
    actor_opt = make_adam(actor.parameters(), lr)
    critic_opt = make_adam(critic.parameters(), lr)
    buffer = ReplayBuffer(buffer_size, (obs_dim,), action_shape=(act_dim,), action_dtype=np.float32)

    # The temperature: log alpha, learned (alpha="auto") or fixed
    learn_alpha = alpha == "auto"
    target_entropy = default_target_entropy(low, high) if target_entropy is None else float(target_entropy)
    log_alpha = torch.zeros((), device=device, requires_grad=learn_alpha)   # alpha starts at 1
    if not learn_alpha:
        with torch.no_grad():
            log_alpha.fill_(math.log(alpha) if alpha > 0 else -math.inf)
    alpha_opt = make_adam([log_alpha], lr) if learn_alpha else None
    extra: dict = {"log_alpha": log_alpha}

    if variant == "v2":
        critic_targ = copy.deepcopy(critic)
        freeze(critic_targ)
        extra["critic_target"] = critic_targ
    else:
        value = ValueNet(obs_dim, hidden, activation).to(device)
        value_targ = copy.deepcopy(value)
        freeze(value_targ)
        value_opt = make_adam(value.parameters(), lr)
        extra.update(value=value, value_target=value_targ)

    def update(batch) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """One gradient step of every network on a minibatch; returns the critic loss, the actor loss and
        log pi of the fresh actions (all detached)."""
        alpha_now = log_alpha.exp().detach()
        if variant == "v2":                                                          # Eq. 3.23, v2's target
            critic_loss = sac_critic_loss(critic, critic_targ, actor, batch, alpha=alpha_now, gamma=gamma)
        else:                                                                        # Eq. 3.23 with V'
            critic_loss = sac_v1_critic_loss(critic, value_targ, batch, gamma=gamma)
        gradient_step(critic_opt, critic_loss)
        actor_loss, logp, q_pi = sac_actor_loss(actor, critic, batch[0], alpha=alpha_now)  # Eq. 3.24
        gradient_step(actor_opt, actor_loss)
        if learn_alpha:                                                              # the temperature
            gradient_step(alpha_opt, sac_alpha_loss(log_alpha, logp, target_entropy))
        if variant == "v2":
            polyak_update(critic_targ, critic, tau)
        else:                                                                        # Eq. 3.22, new alpha
            gradient_step(value_opt, sac_value_loss(value, batch[0], q_pi, logp, alpha=log_alpha.exp().detach()))
            polyak_update(value_targ, value, tau)
        return critic_loss.detach(), actor_loss.detach(), logp

    # The loop: act, step, store, learn (Haarnoja et al. 2018b, Algorithm 1)
    env.action_space.seed(seed)
    obs, _ = env.reset(seed=seed)
    obs = np.asarray(obs, dtype=np.float32)
    evaluations = Evaluations(env, every=eval_every, episodes=eval_episodes, total_steps=total_steps, seed=seed,
                              eval_seed=eval_seed, info_keys=eval_info, device=device)
    episode_steps, episode_returns, ep_ret = [], [], 0.0
    logs: dict[str, list] = {k: [] for k in LOG_KEYS}
    bar = progress_bar(total=total_steps, desc=f"SAC-{variant}", disable=None if progress is None else not progress)
    start, cpu_start = time.perf_counter(), time.process_time()
    try:
        if eval_at_start:
            evaluations.run(0, actor)
        for t in range(1, total_steps + 1):
            if t <= learning_starts:                      # fill the buffer with uniform random actions first
                a = env.action_space.sample()
            else:                                         # then sample a ~ pi(.|s)
                with torch.inference_mode():
                    a = actor(torch.from_numpy(obs).to(device), with_log_prob=False)[0].cpu().numpy()
            next_obs, r, terminated, truncated, _ = env.step(a)
            next_obs = np.asarray(next_obs, dtype=np.float32)
            buffer.add(obs, a, r, next_obs, terminated)   # terminated only: a time limit still bootstraps
            ep_ret += float(r)
            if terminated or truncated:
                episode_steps.append(t), episode_returns.append(ep_ret)
                bar.set_postfix(ret=ep_ret)
                obs, _ = env.reset()
                obs, ep_ret = np.asarray(obs, dtype=np.float32), 0.0
            else:
                obs = next_obs

            if update_due(t, len(buffer), learning_starts=learning_starts, batch_size=batch_size,
                          train_every=train_every):
                critic_loss, actor_loss, logp = update(to_tensors(buffer.sample(batch_size, rng), device))
                if t % log_every == 0:
                    alpha_now, entropy = float(log_alpha.detach().exp()), float(-logp.mean())
                    for k, v in zip(LOG_KEYS, (t, critic_loss.item(), actor_loss.item(), alpha_now, entropy)):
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
        f"SAC-{variant}", actor=actor, critic=critic, episode_steps=episode_steps, episode_returns=episode_returns,
        logs=logs, evaluations=evaluations, train_seconds=train_seconds, cpu_seconds=cpu_seconds,
        total_steps=total_steps, extra=extra, device=device,
        config=dict(variant=variant, hidden=tuple(hidden), activation=activation, lr=lr, gamma=gamma, tau=tau,
                    batch_size=batch_size, learning_starts=learning_starts, alpha=alpha,
                    target_entropy=target_entropy, n_critics=n_critics, updates_per_step=1 / train_every))


# ----------------------------------------------------------------------------------------------------
# The losses of one update, on a minibatch ``(obs, actions, rewards, next_obs, 1 - terminated)``
# ----------------------------------------------------------------------------------------------------

def sac_critic_loss(critic: EnsembleQ, critic_targ: EnsembleQ, actor: SquashedGaussianActor, batch, *,
                    alpha: torch.Tensor | float, gamma: float) -> torch.Tensor:
    """SAC v2's critic loss: each critic's mean squared error against the soft TD target, summed over critics.

    The target is computed without gradients from the twin target critics and a fresh next action
    ``a' ~ pi(.|s')``; ``alpha`` is the current temperature (a number or a detached tensor).
    """
    o, a, r, o2, not_done = batch
    # y = r + gamma (1 - terminated) (min_k Q'_k(s', a') - alpha log pi(a'|s'))   (Haarnoja et al. 2018b, Eq. 3 and 5)
    with torch.no_grad():
        a2, logp2 = actor(o2)
        soft_q = critic_targ(o2, a2).min(0).values - alpha * logp2
        y = r + gamma * not_done * soft_q
    return ((critic(o, a) - y) ** 2).mean(1).sum()


def sac_v1_critic_loss(critic: EnsembleQ, value_targ: ValueNet, batch, *, gamma: float) -> torch.Tensor:
    """SAC v1's critic loss: the critics regress on ``r + gamma (1 - terminated) V'(s')`` (Eq. 3.23, corrected)."""
    o, a, r, o2, not_done = batch
    with torch.no_grad():
        y = r + gamma * not_done * value_targ(o2)
    return ((critic(o, a) - y) ** 2).mean(1).sum()


def sac_value_loss(value: ValueNet, obs: torch.Tensor, q_pi: torch.Tensor, logp: torch.Tensor, *,
                   alpha: torch.Tensor | float) -> torch.Tensor:
    """SAC v1's state-value loss (Eq. 3.22): ``V(s)`` regresses on ``min_k Q_k(s, a~) - alpha log pi(a~|s)``,
    with ``a~`` the fresh action of the actor update (``q_pi`` and ``logp`` detached)."""
    return ((value(obs) - (q_pi - alpha * logp)) ** 2).mean()


def sac_actor_loss(actor: SquashedGaussianActor, critic: EnsembleQ, obs: torch.Tensor, *,
                   alpha: torch.Tensor | float) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The policy loss of both variants and what the other updates reuse: ``(loss, log pi, min_k Q)``.

    A reparameterised action ``a~ = tanh(mu + sigma eps)`` keeps the gradient flowing from the critic into
    the actor; the critic's own weights get no gradient. The last two outputs are detached.
    """
    # Eq. 3.24: minimise E[alpha log pi(a~|s) - min_k Q_k(s, a~)]
    a_pi, logp = actor(obs)
    freeze(critic)
    q_pi = critic(obs, a_pi).min(0).values
    freeze(critic, False)
    loss = (alpha * logp - q_pi).mean()
    return loss, logp.detach(), q_pi.detach()


def sac_alpha_loss(log_alpha: torch.Tensor, logp: torch.Tensor, target_entropy: float) -> torch.Tensor:
    """The temperature's loss, ``-log(alpha) (log pi(a~|s) + target_entropy)`` averaged (Haarnoja et al. 2018b,
    Eq. 18 with log alpha as the parameter): its gradient raises alpha while the entropy ``-log pi`` is below
    the target, and lowers it while above. ``logp`` must be detached."""
    return -(log_alpha * (logp + target_entropy)).mean()


def pretrained_pendulum_actor() -> SquashedGaussianActor:
    """The SAC (v2) Pendulum-v1 actor shipped in ``irl_course/data/sac_pendulum_actor.npz``.

    Regenerate it with ``python benchmarks/make_ac_curves.py``; loaded without pickle.
    """
    from pathlib import Path

    from irl_course.deep.actor_critic_nets import load_state_npz

    state, meta = load_state_npz(Path(__file__).resolve().parents[1] / "data" / "sac_pendulum_actor.npz")
    actor = SquashedGaussianActor(int(meta["obs_dim"]), meta["low"], meta["high"], tuple(int(h) for h in meta["hidden"]))
    actor.load_state_dict(state)
    return actor.eval()

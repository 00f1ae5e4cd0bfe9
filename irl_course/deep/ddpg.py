"""Deep Deterministic Policy Gradient (thesis §3.3.1, Algorithm 3; Lillicrap et al. 2015).

DDPG is DQN for continuous actions. The critic ``Q(s, a)`` takes the action as an input and is
trained by TD learning from a replay buffer against slowly moving target networks; the actor
``mu(s)`` is trained to output the action the critic likes best, by following
``grad_a Q(s, a) * grad_theta mu(s)`` (thesis Eq. 3.20, the deterministic policy gradient).

The loop below follows Algorithm 3 line by line. The thesis's extracted listing is garbled; we number
it 1-2 initialise, 3-4 loops, 5 act with noise, 6 step, 7 store, 8 sample, 9 target ``y_i``,
10 critic loss, 11 actor gradient, 12 target update. Three details the listing leaves out, which any
working implementation needs:

* ``y_i = r_i + gamma (1 - terminated_i) Q'(s_{i+1}, mu'(s_{i+1}))``: no bootstrap from a terminal
  state. A time limit (``truncated``) is not terminal, so we do bootstrap through it.
* Line 5 reads ``mu(s | theta^Q)``; it is the actor's weights ``theta^mu``.
* The first ``learning_starts`` steps use uniform random actions to fill the buffer.

:func:`ddpg` holds the whole loop, as do :func:`~irl_course.deep.td3.td3` and :func:`~irl_course.deep.sac.sac`.
The plain helpers the three share (:func:`~irl_course.deep.off_policy.update_due`, the evaluations and the best
snapshot, :class:`~irl_course.deep.off_policy.ACResult`, ...) live in :mod:`irl_course.deep.off_policy`;
they are importable from here too.
"""

from __future__ import annotations

import copy
import time
from typing import Sequence

import numpy as np
import torch

from irl_course.deep.actor_critic_nets import ActorPolicy, DeterministicActor, QCritic, freeze  # noqa: F401 (ActorPolicy: re-exported)
from irl_course.deep.buffers import ReplayBuffer
from irl_course.deep.nets import make_adam, polyak_update
from irl_course.deep.noise import make_noise

# Re-exported too: older code, robot/envs/transfer.py and the notebooks import these helpers from this module.
from irl_course.deep.off_policy import (  # noqa: F401
    EVAL_SEED,
    HELDOUT_SEED,
    LOG_KEYS,
    ACResult,
    BestSnapshot,
    Evaluations,
    check_box_env,
    check_off_policy_run,
    eval_env_copies,
    evaluate_actor,
    first_step_reaching,
    off_policy_result,
    play_episodes,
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


def ddpg(env, *, total_steps: int = 15_000, seed: int = 0,
         actor_hidden: Sequence[int] = (256, 256), critic_hidden: Sequence[int] = (256, 256),
         activation: str = "relu", actor_lr: float = 1e-3, critic_lr: float = 1e-3,
         gamma: float = 0.98, tau: float = 0.005, batch_size: int = 256, buffer_size: int = 100_000,
         learning_starts: int = 1_000, noise: str = "gaussian", noise_sigma: float = 0.1,
         eval_every: int = 1_000, eval_episodes: int = 10, eval_info: Sequence[str] = (),
         eval_at_start: bool = False, eval_seed: int | None = None, log_every: int = 100, init_from: ACResult | None = None,
         train_every: int = 1, device="auto", progress: bool | None = None) -> ACResult:
    """Train DDPG on ``env`` (flat Box observations and a bounded Box action space).

    ``noise`` is ``"gaussian"``, ``"ou"`` (Ornstein-Uhlenbeck, the thesis's choice) or ``"none"``, with
    ``noise_sigma`` in units of the action box's half-width: the standard deviation of Gaussian noise, or
    the per-step sigma of the OU process (whose stationary standard deviation is sigma / sqrt(2 theta),
    about 1.8 sigma for theta = 0.15). ``eval_every`` env steps
    (0: never) the deterministic policy plays ``eval_episodes`` episodes on a copy of the env; those
    steps are not counted in ``train_seconds``. One gradient step per env step (per ``train_every`` env
    steps if > 1) after ``learning_starts`` uniform-random steps, once the buffer holds ``batch_size``
    transitions. ``eval_info`` names keys of
    the evaluation episodes' final ``info`` to average and record in
    ``history.eval_info`` (e.g. ``("is_success", "distance")`` for the reach tasks; nan where absent);
    ``eval_at_start`` adds an evaluation at step 0, before any training. Evaluation episode i resets with
    ``eval_seed + i``, by default ``seed + 10_000 + i`` (the course's one rule,
    :func:`~irl_course.utils.envs.training_eval_seed`).

    ``init_from``: an earlier DDPG result whose four networks (actor, critic and both targets) are copied
    and trained further, instead of new ones: pre-training in one simulator and fine-tuning in another
    (thesis §7.4). The copies leave ``init_from`` untouched; the architecture arguments are then ignored
    (``config`` records ``init_from``'s), and the observation and action spaces must match the ones it was
    trained on. Only the weights carry over: the replay buffer and the Adam moments start afresh.
    """
    check_positive_int(total_steps=total_steps, batch_size=batch_size, buffer_size=buffer_size, train_every=train_every)
    check_nonneg_int(learning_starts=learning_starts, eval_every=eval_every, eval_episodes=eval_episodes)
    check_gamma(gamma), check_probability(tau=tau), check_positive(actor_lr=actor_lr, critic_lr=critic_lr)
    check_nonneg(noise_sigma=noise_sigma)
    env = make_env(env)
    obs_dim, act_dim, low, high = check_box_env(env, "ddpg")
    check_off_policy_run(total_steps=total_steps, learning_starts=learning_starts, batch_size=batch_size,
                         buffer_size=buffer_size, eval_every=eval_every, eval_episodes=eval_episodes,
                         eval_at_start=eval_at_start, log_every=log_every, train_every=train_every)
    device = resolve_device(device)
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)

    if init_from is None:
        # Algorithm 3, line 1: critic Q(s, a | theta^Q) and actor mu(s | theta^mu)
        actor = DeterministicActor(obs_dim, low, high, actor_hidden, activation).to(device)
        critic = QCritic(obs_dim, act_dim, critic_hidden, activation).to(device)
        # line 2: target networks start as copies
        actor_targ, critic_targ = copy.deepcopy(actor), copy.deepcopy(critic)
    else:
        actor, critic, actor_targ, critic_targ = copies_to_continue(init_from, obs_dim, low, high, device)
    freeze(actor_targ), freeze(critic_targ)
    architecture = (dict(actor_hidden=tuple(actor_hidden), critic_hidden=tuple(critic_hidden), activation=activation)
                    if init_from is None else {k: init_from.config[k] for k in ("actor_hidden", "critic_hidden",
                                                                                 "activation")})
    actor_opt = make_adam(actor.parameters(), actor_lr)
    critic_opt = make_adam(critic.parameters(), critic_lr)
    buffer = ReplayBuffer(buffer_size, (obs_dim,), action_shape=(act_dim,), action_dtype=np.float32)
    explore = make_noise(noise, (act_dim,), sigma=noise_sigma, seed=seed)
    half = (high - low) / 2

    # lines 3-4: the loop over episodes and their steps, run as one stream of env steps
    env.action_space.seed(seed)
    obs, _ = env.reset(seed=seed)
    obs = np.asarray(obs, dtype=np.float32)
    explore.reset()                                   # a new random process N for each episode
    evaluations = Evaluations(env, every=eval_every, episodes=eval_episodes, total_steps=total_steps, seed=seed,
                              eval_seed=eval_seed, info_keys=eval_info, device=device)
    episode_steps, episode_returns, ep_ret = [], [], 0.0
    logs: dict[str, list] = {k: [] for k in LOG_KEYS}
    bar = progress_bar(total=total_steps, desc="DDPG", disable=None if progress is None else not progress)
    start, cpu_start = time.perf_counter(), time.process_time()
    try:
        if eval_at_start:
            evaluations.run(0, actor)
        for t in range(1, total_steps + 1):
            if t <= learning_starts:                  # uniform random actions fill the buffer first
                a = env.action_space.sample()
            else:                                     # line 5: a = mu(s | theta^mu) + N, inside the box
                with torch.inference_mode():
                    a = actor(torch.from_numpy(obs).to(device)).cpu().numpy()
                a = np.clip(a + half * explore(), low, high).astype(np.float32)
            next_obs, r, terminated, truncated, _ = env.step(a)                        # line 6
            next_obs = np.asarray(next_obs, dtype=np.float32)
            buffer.add(obs, a, r, next_obs, terminated)                                # line 7 (not truncated)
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
                batch = to_tensors(buffer.sample(batch_size, rng), device)                # line 8
                critic_loss, actor_loss = ddpg_update(actor, critic, actor_targ, critic_targ, actor_opt,  # 9-12
                                                      critic_opt, batch, gamma=gamma, tau=tau)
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
        "DDPG", actor=actor, critic=critic, episode_steps=episode_steps, episode_returns=episode_returns, logs=logs,
        evaluations=evaluations, train_seconds=train_seconds, cpu_seconds=cpu_seconds, total_steps=total_steps,
        device=device, extra={"actor_target": actor_targ, "critic_target": critic_targ},
        config=dict(**architecture, actor_lr=actor_lr, critic_lr=critic_lr, gamma=gamma, tau=tau, batch_size=batch_size,
                    learning_starts=learning_starts, noise=noise, noise_sigma=noise_sigma, updates_per_step=1 / train_every,
                    init_from=None if init_from is None else init_from.config))


def copies_to_continue(init_from: ACResult, obs_dim: int, low: np.ndarray, high: np.ndarray, device):
    """Copies of ``init_from``'s actor, critic, target actor and target critic, after checking that they
    fit this env: same observation size, same action box."""
    if not isinstance(init_from, ACResult) or init_from.algorithm != "DDPG":
        raise TypeError(f"init_from must be the result of ddpg(), got {type(init_from).__name__}"
                        + (f" of {init_from.algorithm}" if isinstance(init_from, ACResult) else ""))
    actor = init_from.actor
    trained_obs_dim = actor.net[0].in_features
    trained_low, trained_high = actor.rescale.low.cpu().numpy(), actor.rescale.high.cpu().numpy()
    if trained_obs_dim != obs_dim:
        raise ValueError(f"init_from was trained on {trained_obs_dim}-dimensional observations; this env has {obs_dim}")
    if trained_low.shape != low.shape or not (np.allclose(trained_low, low) and np.allclose(trained_high, high)):
        raise ValueError(f"init_from's actor acts in the box [{trained_low}, {trained_high}]; this env's action "
                         f"space is [{low}, {high}]")
    nets = (init_from.actor, init_from.critic, init_from.extra["actor_target"], init_from.extra["critic_target"])
    return tuple(copy.deepcopy(n).to(device) for n in nets)


def ddpg_update(actor, critic, actor_targ, critic_targ, actor_opt, critic_opt, batch, *, gamma: float,
                tau: float) -> tuple[torch.Tensor, torch.Tensor]:
    """One DDPG update on a minibatch ``(obs, actions, rewards, next_obs, 1 - terminated)``: Algorithm 3,
    lines 9-12. Returns the (detached) critic and actor losses."""
    o, a, r, o2, not_done = batch
    with torch.no_grad():                                                              # line 9
        y = r + gamma * not_done * critic_targ(o2, actor_targ(o2))
    critic_loss = ((critic(o, a) - y) ** 2).mean()                                     # line 10
    critic_opt.zero_grad(set_to_none=True)
    critic_loss.backward()
    critic_opt.step()
    freeze(critic)            # line 11: the actor ascends Q; the critic's weights stay put (Eq. 3.20)
    actor_loss = -critic(o, actor(o)).mean()
    actor_opt.zero_grad(set_to_none=True)
    actor_loss.backward()
    actor_opt.step()
    freeze(critic, False)
    polyak_update(critic_targ, critic, tau)                                            # line 12
    polyak_update(actor_targ, actor, tau)
    return critic_loss.detach(), actor_loss.detach()

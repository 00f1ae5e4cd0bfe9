"""Deep Q-learning and its improvements (thesis section 3.1, Eq. 3.1-3.6): DQN up to Rainbow-lite.

DQN replaces the Q-table of chapter 02 by a network Q(s, . | theta) and turns the Q-learning update
into a regression on minibatches from a replay buffer. One gradient step minimises the TD error

    y     = R + gamma * max_a' Q(s', a' | theta')     (Eq. 3.2: a target network theta' computes it)
    loss  = Huber(y - Q(s, a | theta))                (Eq. 3.1 as a least-squares-like problem)

where y is not differentiated (it is a label) and has no bootstrap term after a terminal state.
A time limit (``truncated``) is not a terminal state: there the target still bootstraps.

Five improvements, each switched on independently (Rainbow without the distributional head):

===============  ====================================================================  ============
``double``       online net picks a' = argmax Q(s', . | theta), target net values it   Eq. 3.4
``dueling``      Q = V + A - mean(A)                                                   Fig. 3.3
``n_step``       sum n rewards before bootstrapping with gamma^n                       Eq. 3.5
``prioritized``  replay transitions in proportion to |TD error|^alpha, IS-weighted     Schaul 2016
``noisy``        learnable parameter noise instead of epsilon-greedy exploration       Eq. 3.6
===============  ====================================================================  ============

The default hyper-parameters are RL Baselines3 Zoo's tuned DQN for CartPole-v1 (Raffin 2020): note
the bursty schedule, 128 gradient steps every 256 environment steps, and a target network copied
every 10 steps, which in effect refreshes it once per burst. ``HYPERPARAMETERS`` also holds the Zoo's
MountainCar-v0 values. The target network is updated by :func:`irl_course.deep.nets.polyak_update`
(``tau=1``: a hard copy every ``target_update_interval`` steps; ``tau<1``: Polyak averaging).
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass, field
from typing import Sequence

import gymnasium as gym
import numpy as np
import torch
from torch import nn

from irl_course.deep.buffers import ReplayBuffer
from irl_course.deep.n_step import NStepCollector
from irl_course.deep.nets import make_adam, polyak_update
from irl_course.deep.off_policy import BestSnapshot
from irl_course.deep.prioritized_replay import PrioritizedReplayBuffer
from irl_course.deep.q_networks import GreedyPolicy, QNetwork, double_dqn_next_values, td_targets
from irl_course.deep.saving import save_result_policy
from irl_course.utils.device import resolve_device
from irl_course.utils.envs import EVAL_SEED, make_env, play_lockstep, training_eval_seed  # noqa: F401
from irl_course.utils.history import TrainingHistory
from irl_course.utils.progress import progress as progress_bar
from irl_course.utils.validation import (
    check_gamma,
    check_nonneg_int,
    check_positive,
    check_positive_int,
    check_probability,
)

# RL Baselines3 Zoo, hyperparams/dqn.yml (the values the Zoo's benchmark reports).
HYPERPARAMETERS = {
    "CartPole-v1": dict(learning_rate=2.3e-3, batch_size=64, buffer_size=100_000, learning_starts=1000, gamma=0.99,
                        target_update_interval=10, train_freq=256, gradient_steps=128, exploration_fraction=0.16,
                        exploration_final_eps=0.04, hidden=(256, 256)),
    "MountainCar-v0": dict(learning_rate=4e-3, batch_size=128, buffer_size=10_000, learning_starts=1000, gamma=0.98,
                           target_update_interval=600, train_freq=16, gradient_steps=8, exploration_fraction=0.2,
                           exploration_final_eps=0.07, hidden=(256, 256)),
}

# A small, fast configuration for short budgets (tests, the demo): one gradient step per env step on a
# (64, 64) network and a Polyak-averaged target. At 12k steps its greedy return depends strongly on the
# seed (measured: 500, 119, 161 for seeds 0, 1, 2); the Zoo values above are the benchmark configuration.
QUICK_CARTPOLE = dict(hidden=(64, 64), learning_rate=1e-3, tau=0.01, target_update_interval=1, train_freq=1,
                      gradient_steps=1, learning_starts=500, exploration_fraction=0.2, exploration_final_eps=0.02,
                      double=True)


@dataclass
class DQNResult:
    """What :func:`dqn` returns.

    ``best_policy`` is the greedy policy of ``best_q_network``, a frozen copy of the online network at
    ``history.best_eval_step``, the greedy evaluation with the highest mean return (of tied ones the last). It
    is there whenever the run evaluated (``eval_every`` set; the final network is always evaluated too) and
    ``None`` when evaluation is off, the default. ``save(path)`` writes ``policy`` (``best=True``:
    ``best_policy``) to one file that :func:`irl_course.deep.load_policy` reads back.
    """

    q_network: QNetwork            # the online network, in eval mode (noisy layers use their means)
    target_network: QNetwork
    policy: "GreedyPolicy"         # obs -> argmax_a Q(obs, a)
    history: TrainingHistory       # logs: "losses" (per gradient step), "episode_lengths", "epsilons"
    config: dict = field(default_factory=dict)
    train_seconds: float = 0.0     # wall-clock of the training loop, greedy evaluations excluded
    eval_seconds: float = 0.0
    best_q_network: QNetwork | None = None   # a frozen copy of the online network at history.best_eval_step
    best_policy: "GreedyPolicy | None" = None  # its greedy policy (None without evaluations)
    cpu_seconds: float = 0.0       # CPU time of this process over training, greedy evaluations excluded
    eval_cpu_seconds: float = 0.0

    def save(self, path, *, best: bool = False):
        """Write ``policy`` (or ``best_policy``) to ``path``: :func:`irl_course.deep.saving.save_policy`."""
        return save_result_policy(self, path, best=best, trainer="DQN", config=self.config)

    @property
    def steps_per_second(self) -> float:
        return self.config["total_steps"] / self.train_seconds if self.train_seconds > 0 else float("nan")

    def first_solved_step(self, threshold: float) -> int | None:
        """The first evaluation step whose mean greedy return reached ``threshold`` (None if never)."""
        return self.history.first_step_reaching(threshold)


def check_dqn_env(env: gym.Env) -> tuple[int, int]:
    """DQN needs a discrete action space and flat (1-D Box) observations; return (obs_dim, n_actions)."""
    if not isinstance(env.action_space, gym.spaces.Discrete):
        hint = (" For continuous actions use ddpg or sac (chapter 05, irl_course.deep)."
                if isinstance(env.action_space, gym.spaces.Box) else "")
        raise ValueError(f"DQN needs a Discrete action space (one Q-value per action), got {env.action_space}.{hint}")
    space = env.observation_space
    if not isinstance(space, gym.spaces.Box) or len(space.shape) != 1:
        raise ValueError(
            f"DQN's MLP needs flat observations (a 1-D Box), got {space}. Flatten or one-hot encode them first "
            "(gymnasium.wrappers.FlattenObservation); for small discrete state spaces the tabular q_learning of "
            "chapter 02 is the better tool.")
    return int(space.shape[0]), int(env.action_space.n)


def linear_schedule(start: float, end: float, duration: float, t: float) -> float:
    """``start`` at t = 0, linearly to ``end`` at t = duration, then constant."""
    if duration <= 0:
        return end
    return start + (end - start) * min(1.0, t / duration)


def dqn_loss(q: nn.Module, target: nn.Module, obs: torch.Tensor, actions: torch.Tensor, rewards: torch.Tensor,
             next_obs: torch.Tensor, terminated: torch.Tensor, discounts: torch.Tensor, *, double: bool = False,
             loss: str = "huber", weights: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """The TD loss of one minibatch, as :func:`dqn` minimises it; returns ``(loss, td_error)``.

    ``discounts`` holds gamma^n for each transition (n = its number of summed rewards, 1 without n-step
    returns), ``terminated`` is a bool tensor (a truncated transition is not terminated, so it bootstraps).
    ``double`` picks the next action with ``q`` and values it with ``target``; ``loss`` is ``"huber"``
    (the smooth L1 loss, quadratic within 1 of the target) or ``"mse"``; ``weights`` are prioritized
    replay's importance-sampling weights. ``td_error = y - Q(s, a)`` is detached, for new priorities.
    """
    # Eq. 3.1-3.5: y = r + gamma^n (1 - terminated) max_a' Q'(s', a'), regressed by Q(s, a)
    with torch.no_grad():                          # the target y is a label: no gradient through it
        next_target_q = target(next_obs)
        if double:                                 # Eq. 3.4
            next_values = double_dqn_next_values(q(next_obs), next_target_q)
        else:                                      # Eq. 3.2-3.3
            next_values = next_target_q.max(dim=1).values
        y = td_targets(rewards, terminated, discounts, next_values)  # Eq. 3.2 / 3.5
    q_sa = q(obs).gather(1, actions.unsqueeze(1)).squeeze(1)
    if loss == "huber":
        per_sample = nn.functional.smooth_l1_loss(q_sa, y, reduction="none")
    elif loss == "mse":
        per_sample = nn.functional.mse_loss(q_sa, y, reduction="none")
    else:
        raise ValueError(f"loss must be 'huber' or 'mse', got {loss!r}")
    mean_loss = per_sample.mean() if weights is None else (weights * per_sample).mean()
    return mean_loss, (y - q_sa).detach()


def dqn(env, *, total_steps: int = 50_000, seed: int = 0,
        double: bool = False, dueling: bool = False, n_step: int = 1, prioritized: bool = False, noisy: bool = False,
        learning_rate: float = 2.3e-3, learning_rate_final: float | None = None, batch_size: int = 64,
        buffer_size: int = 100_000, learning_starts: int = 1000,
        gamma: float = 0.99, target_update_interval: int = 10, tau: float = 1.0, train_freq: int = 256,
        gradient_steps: int = 128, exploration_initial_eps: float = 1.0, exploration_fraction: float = 0.16,
        exploration_final_eps: float = 0.04, hidden: Sequence[int] = (256, 256), loss: str = "huber",
        max_grad_norm: float | None = 10.0,
        per_alpha: float = 0.6, per_beta0: float = 0.4, noisy_sigma0: float = 0.5,
        eval_every: int | None = None, eval_episodes: int = 10, eval_env=None, eval_seed: int | None = None,
        torch_threads: int | None = 1, device="auto", progress: bool | None = None) -> DQNResult:
    """Train a DQN (with any subset of its improvements) for ``total_steps`` environment steps.

    Parameters
    ----------
    env:
        A Gymnasium id, factory or instance with flat Box observations and Discrete actions.
    double, dueling, n_step, prioritized, noisy:
        The improvements of the table in the module docstring (``n_step=1``: ordinary one-step targets).
        With ``noisy=True`` the epsilon-greedy exploration is switched off (epsilon = 0 once
        ``learning_starts`` steps of random play have filled the buffer), and the acting noise is
        drawn afresh at every step.
    learning_rate, learning_rate_final:
        Adam's step size; with ``learning_rate_final`` set, it falls linearly from ``learning_rate`` at
        the first gradient step to ``learning_rate_final`` at ``total_steps``.
    train_freq, gradient_steps:
        Every ``train_freq`` env steps (once ``learning_starts`` have passed), take ``gradient_steps``
        minibatch steps of size ``batch_size``.
    target_update_interval, tau:
        Every ``target_update_interval`` env steps, theta' <- (1 - tau) theta' + tau theta.
    exploration_*:
        epsilon goes linearly from ``exploration_initial_eps`` to ``exploration_final_eps`` over the
        first ``exploration_fraction * total_steps`` steps.
    loss, max_grad_norm:
        ``"huber"`` or ``"mse"`` (:func:`dqn_loss`); the gradient is clipped to norm ``max_grad_norm``
        (None: no clipping).
    per_alpha, per_beta0:
        Prioritized replay's exponent alpha and initial importance-sampling exponent beta (annealed
        linearly to 1 at ``total_steps``).
    eval_every, eval_episodes, eval_env, eval_seed:
        Every ``eval_every`` steps and at the last, run ``eval_episodes`` greedy episodes (episode i reset with
        ``eval_seed + i``, default ``seed + 10_000 + i``: the course's one rule,
        :func:`~irl_course.utils.envs.training_eval_seed`) on copies of ``eval_env`` (default: ``env``'s
        registered spec).
        The network of the evaluation with the highest mean return is kept as ``result.best_policy``
        (``result.policy`` is the last one; without evaluations, the default, ``best_policy`` is None); judge
        either with :func:`irl_course.evaluate_policy`, whose default starts these evaluations never use.
    torch_threads:
        CPU threads torch may use while training (restored afterwards; None leaves torch's setting
        alone). Networks this small run fastest on one thread, and far slower on two busy cores.
    """
    previous_threads = torch.get_num_threads()
    if torch_threads is not None:
        torch.set_num_threads(torch_threads)
    try:
        return _dqn(
            env, total_steps=total_steps, seed=seed, double=double, dueling=dueling, n_step=n_step,
            prioritized=prioritized, noisy=noisy, learning_rate=learning_rate,
            learning_rate_final=learning_rate_final, batch_size=batch_size, buffer_size=buffer_size,
            learning_starts=learning_starts, gamma=gamma, target_update_interval=target_update_interval, tau=tau,
            train_freq=train_freq, gradient_steps=gradient_steps, exploration_initial_eps=exploration_initial_eps,
            exploration_fraction=exploration_fraction, exploration_final_eps=exploration_final_eps, hidden=hidden,
            loss=loss, max_grad_norm=max_grad_norm, per_alpha=per_alpha, per_beta0=per_beta0,
            noisy_sigma0=noisy_sigma0, eval_every=eval_every, eval_episodes=eval_episodes, eval_env=eval_env,
            eval_seed=eval_seed, device=device, progress=progress)
    finally:
        torch.set_num_threads(previous_threads)


def _dqn(env, *, total_steps, seed, double, dueling, n_step, prioritized, noisy, learning_rate, learning_rate_final,
         batch_size, buffer_size, learning_starts, gamma, target_update_interval, tau, train_freq, gradient_steps,
         exploration_initial_eps, exploration_fraction, exploration_final_eps, hidden, loss, max_grad_norm,
         per_alpha, per_beta0, noisy_sigma0, eval_every, eval_episodes, eval_env, eval_seed, device, progress) -> DQNResult:
    env = make_env(env)
    obs_dim, n_actions = check_dqn_env(env)
    check_positive_int(total_steps=total_steps, batch_size=batch_size, buffer_size=buffer_size, train_freq=train_freq,
                       gradient_steps=gradient_steps, target_update_interval=target_update_interval, n_step=n_step)
    check_nonneg_int(learning_starts=learning_starts), check_gamma(gamma), check_positive(learning_rate=learning_rate)
    check_probability(tau=tau, exploration_initial_eps=exploration_initial_eps, exploration_fraction=exploration_fraction,
                      exploration_final_eps=exploration_final_eps)
    if learning_rate_final is not None and not 0 <= learning_rate_final <= learning_rate:
        raise ValueError(f"learning_rate_final must lie in [0, learning_rate], got {learning_rate_final}")
    if loss not in ("huber", "mse"):
        raise ValueError(f"loss must be 'huber' or 'mse', got {loss!r}")
    config = dict(
        total_steps=total_steps, seed=seed, double=double, dueling=dueling, n_step=n_step, prioritized=prioritized,
        noisy=noisy, learning_rate=learning_rate, learning_rate_final=learning_rate_final, batch_size=batch_size,
        buffer_size=buffer_size, learning_starts=learning_starts, gamma=gamma,
        target_update_interval=target_update_interval, tau=tau, train_freq=train_freq, gradient_steps=gradient_steps,
        exploration_initial_eps=exploration_initial_eps, exploration_fraction=exploration_fraction,
        exploration_final_eps=exploration_final_eps, hidden=hidden, loss=loss, max_grad_norm=max_grad_norm,
        per_alpha=per_alpha, per_beta0=per_beta0, noisy_sigma0=noisy_sigma0, eval_every=eval_every,
        eval_episodes=eval_episodes, eval_seed=training_eval_seed(seed, eval_seed), device=device, progress=progress)
    device = resolve_device(device)
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)

    q = QNetwork(obs_dim, n_actions, hidden, dueling=dueling, noisy=noisy, sigma0=noisy_sigma0).to(device)
    target = copy.deepcopy(q)
    for p in target.parameters():
        p.requires_grad_(False)
    optimizer = make_adam(q.parameters(), learning_rate)
    buffer_args = dict(obs_shape=(obs_dim,), obs_dtype=np.float32, action_shape=(), action_dtype=np.int64)
    buffer = (PrioritizedReplayBuffer(buffer_size, **buffer_args, alpha=per_alpha) if prioritized
              else ReplayBuffer(buffer_size, **buffer_args))
    collector = NStepCollector(n_step, gamma)
    discount_of = torch.tensor(gamma ** np.arange(n_step + 1), dtype=torch.float32, device=device)  # gamma^k
    act = GreedyPolicy(q, obs_dim, device)
    eval_envs = _eval_envs(env, eval_env, eval_episodes) if eval_every else []

    ep_steps, ep_returns, ep_lengths, ep_eps, losses, eval_steps, eval_returns = [], [], [], [], [], [], []
    best = BestSnapshot()                              # the best network of the greedy evaluations

    def gradient_step(beta: float) -> float:
        if prioritized:
            batch, indices, weights = buffer.sample(batch_size, rng, beta)
        else:
            batch, weights = buffer.sample(batch_size, rng), None
        if noisy:                                      # fresh noise for every minibatch
            q.reset_noise()
            target.reset_noise()
        batch_loss, td_error = dqn_loss(
            q, target, torch.from_numpy(batch.obs).to(device), torch.from_numpy(batch.actions).to(device),
            torch.from_numpy(batch.rewards).to(device), torch.from_numpy(batch.next_obs).to(device),
            torch.from_numpy(batch.terminated).to(device), discount_of[torch.from_numpy(batch.n_steps).to(device).long()],
            double=double, loss=loss, weights=None if weights is None else torch.from_numpy(weights).to(device))
        optimizer.zero_grad(set_to_none=True)
        batch_loss.backward()
        if max_grad_norm is not None:
            nn.utils.clip_grad_norm_(q.parameters(), max_grad_norm, foreach=True)
        optimizer.step()
        if prioritized:
            buffer.update_priorities(indices, td_error.cpu().numpy())
        return batch_loss.item()

    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    obs = np.asarray(obs, dtype=np.float32)
    ep_return, ep_length, eval_seconds, eval_cpu = 0.0, 0, 0.0, 0.0
    bar = progress_bar(total=total_steps, desc="DQN", disable=None if progress is None else not progress)
    start, cpu_start = time.perf_counter(), time.process_time()
    for step in range(1, total_steps + 1):
        # Act: epsilon-greedy on the online network. Noisy nets explore through their noise instead, drawn
        # afresh every step; before learning starts their network is untrained, so they act at random.
        if noisy:
            epsilon = 1.0 if step <= learning_starts else 0.0
            q.reset_noise()
        else:
            epsilon = linear_schedule(exploration_initial_eps, exploration_final_eps,
                                      exploration_fraction * total_steps, step - 1)
        if epsilon > 0 and rng.random() < epsilon:
            action = int(rng.integers(n_actions))
        else:
            action = act(obs)
        next_obs, reward, terminated, truncated, _ = env.step(action)
        next_obs = np.asarray(next_obs, dtype=np.float32)
        # Store: only `terminated` stops the bootstrap; a truncated transition keeps its next state's value.
        for transition in collector.add(obs, action, reward, next_obs, terminated=terminated, truncated=truncated):
            buffer.add(*transition)
        ep_return += float(reward)
        ep_length += 1
        if terminated or truncated:
            ep_steps.append(step), ep_returns.append(ep_return), ep_lengths.append(ep_length), ep_eps.append(epsilon)
            bar.set_postfix(ret=ep_return)
            obs, _ = env.reset()
            obs = np.asarray(obs, dtype=np.float32)
            ep_return, ep_length = 0.0, 0
        else:
            obs = next_obs

        # Learn: a burst of gradient steps every train_freq steps.
        if step >= learning_starts and step % train_freq == 0 and len(buffer) >= batch_size:
            beta = linear_schedule(per_beta0, 1.0, total_steps, step)
            if learning_rate_final is not None:
                for group in optimizer.param_groups:
                    group["lr"] = linear_schedule(learning_rate, learning_rate_final, total_steps - learning_starts,
                                                  step - learning_starts)
            for _ in range(gradient_steps):
                losses.append(gradient_step(beta))
        if step % target_update_interval == 0:
            polyak_update(target, q, tau)              # tau = 1: hard copy theta' <- theta
        if eval_every and (step % eval_every == 0 or step == total_steps):   # the final network too
            t0, cpu0 = time.perf_counter(), time.process_time()
            eval_steps.append(step)
            eval_returns.append(greedy_returns(q, eval_envs, seed=config["eval_seed"], device=device))
            best.offer(step, eval_returns[-1].mean(), q)
            eval_seconds += time.perf_counter() - t0
            eval_cpu += time.process_time() - cpu0
        if step % 100 == 0:
            bar.update(100)
    bar.close()
    train_seconds = time.perf_counter() - start - eval_seconds
    cpu_seconds = time.process_time() - cpu_start - eval_cpu

    q.eval()
    history = TrainingHistory(
        ep_steps, ep_returns, eval_steps, eval_returns,      # TrainingHistory shapes them (evaluations, episodes)
        best_eval_step=best.step, best_eval_mean=best.mean,
        logs={"losses": np.array(losses, dtype=np.float32), "episode_lengths": np.array(ep_lengths, dtype=np.int64),
              "epsilons": np.array(ep_eps, dtype=float)})
    best_policy = None if best.module is None else GreedyPolicy(best.module, obs_dim, device)
    return DQNResult(q, target, act, history, config, train_seconds, eval_seconds, best.module, best_policy,
                     cpu_seconds, eval_cpu)


def _eval_envs(env: gym.Env, eval_env, episodes: int) -> list[gym.Env]:
    """One environment per evaluation episode, so that all episodes can step together."""
    if eval_env is None:
        if env.spec is None:
            raise ValueError("eval_every needs eval_env (a Gymnasium id or factory) for an environment without a spec")
        return [gym.make(env.spec) for _ in range(episodes)]
    if isinstance(eval_env, gym.Env):
        if episodes != 1:
            raise ValueError("pass eval_env as an id or a factory, not an instance, to run several evaluation episodes")
        return [eval_env]
    return [make_env(eval_env) for _ in range(episodes)]


@torch.no_grad()
def greedy_returns(q: nn.Module, envs: list[gym.Env], *, seed: int, device="cpu") -> np.ndarray:
    """Undiscounted returns of one greedy episode in each of ``envs`` (seeded ``seed + i``), all stepped
    together (:func:`~irl_course.utils.envs.play_lockstep`): one batch through the network per time step."""
    was_training = q.training
    q.eval()                                     # noisy layers: the mean network
    try:
        return play_lockstep(lambda obs: q(torch.from_numpy(obs).to(device)).argmax(1).cpu().numpy(), envs,
                             seed=seed)[0]
    finally:
        q.train(was_training)


def pretrained_cartpole_q() -> QNetwork:
    """The ``QUICK_CARTPOLE`` Q-network shipped in ``irl_course/data/dqn_cartpole_q.npz`` (in eval mode).

    Regenerate it with ``python benchmarks/make_dqn_cartpole.py``; loaded without pickle, and
    ``load_state_dict`` refuses a file whose layer names or shapes differ from the network built here.
    """
    from pathlib import Path

    from irl_course.deep.actor_critic_nets import load_state_npz

    path = Path(__file__).resolve().parents[1] / "data" / "dqn_cartpole_q.npz"
    state, meta = load_state_npz(path)
    shape = (int(meta["obs_dim"]), int(meta["n_actions"]), tuple(int(h) for h in meta["hidden"]))
    if shape != (4, 2, tuple(QUICK_CARTPOLE["hidden"])):   # CartPole-v1: 4 observations, 2 actions
        raise ValueError(f"{path} holds a Q-network for obs_dim {shape[0]}, {shape[1]} actions, hidden {shape[2]}; "
                         f"the tour needs CartPole-v1's (4, 2) with hidden {tuple(QUICK_CARTPOLE['hidden'])}. "
                         "Regenerate it with python benchmarks/make_dqn_cartpole.py")
    q = QNetwork(*shape)
    q.load_state_dict(state)
    return q.eval()

"""Deep Deterministic Policy Gradient (thesis §3.3.1, Algorithm 3; Lillicrap et al. 2015).

DDPG is DQN for continuous actions. The critic ``Q(s, a)`` takes the action as an input and is
trained by TD learning from a replay buffer against slowly moving *target* networks; the actor
``mu(s)`` is trained to output the action the critic likes best, by following
``grad_a Q(s, a) * grad_theta mu(s)`` (thesis Eq. 3.20, the deterministic policy gradient).

The loop below follows Algorithm 3 line by line. The thesis's extracted listing is garbled; we number
it 1-2 initialise, 3-4 loops, 5 act with noise, 6 step, 7 store, 8 sample, 9 target ``y_i``,
10 critic loss, 11 actor gradient, 12 target update. Three details the listing leaves out, which any
working implementation needs:

* ``y_i = r_i + gamma (1 - terminated_i) Q'(s_{i+1}, mu'(s_{i+1}))``: no bootstrap from a terminal
  state. A time limit (``truncated``) is not terminal, so we *do* bootstrap through it.
* Line 5 reads ``mu(s | theta^Q)``; it is the actor's weights ``theta^mu``.
* The first ``learning_starts`` steps use uniform random actions to fill the buffer.

The helpers at the bottom (:func:`check_box_env`, :func:`evaluate_actor`, :class:`ACResult`) are
shared with :mod:`irl_course.deep.sac` and :mod:`irl_course.deep.td3`.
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

from irl_course.deep.actor_critic_nets import (
    ActorPolicy,
    DeterministicActor,
    QCritic,
    box_bounds,
    freeze,
)
from irl_course.deep.buffers import ReplayBuffer
from irl_course.deep.nets import make_adam, polyak_update
from irl_course.deep.noise import make_noise
from irl_course.utils.device import resolve_device
from irl_course.utils.envs import make_env
from irl_course.utils.validation import check_gamma, check_nonneg, check_nonneg_int, check_positive, check_positive_int, check_probability
from irl_course.utils.progress import progress as progress_bar

# Evaluation episode i is reset with seed EVAL_SEED + i at every evaluation of every run, whatever the training
# seed: all runs and all arms of a comparison are evaluated on the same start states (DQN and the policy-gradient
# code use seed + 10_000 instead, a different set per training seed).
EVAL_SEED = 10_000


@dataclass
class ACHistory:
    """Per-episode, per-evaluation and per-logging-step records, as NumPy arrays."""

    episode_steps: np.ndarray       # env step at which each training episode ended
    episode_returns: np.ndarray     # its undiscounted return (with exploration)
    eval_steps: np.ndarray          # env step of each deterministic evaluation
    eval_mean: np.ndarray           # mean return of ``eval_episodes`` deterministic episodes
    eval_std: np.ndarray
    log_steps: np.ndarray           # env step of each logged update
    critic_loss: np.ndarray
    actor_loss: np.ndarray
    alpha: np.ndarray               # SAC's temperature (0 for DDPG/TD3)
    entropy: np.ndarray             # SAC: -mean log pi of the sampled actions (nan for DDPG/TD3)
    eval_info: dict = field(default_factory=dict)  # key -> mean over the evaluation episodes of that key of
                                                   # their final ``info`` (e.g. "is_success"), per evaluation


@dataclass
class ACResult:
    """What an actor-critic run learned: networks, a ``policy`` and the ``history``."""

    algorithm: str
    actor: nn.Module
    critic: nn.Module
    policy: ActorPolicy                     # deterministic; ``stochastic_policy`` samples
    stochastic_policy: ActorPolicy
    history: ACHistory
    train_seconds: float                    # wall-clock of the training loop, without evaluations
    cpu_seconds: float                      # CPU time of this process over the same loop (less noisy when shared)
    total_steps: int
    config: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)   # e.g. SAC v1's value network, target networks

    @property
    def steps_per_second(self) -> float:
        return self.total_steps / max(self.train_seconds, 1e-9)


def ddpg(env, *, total_steps: int = 15_000, seed: int = 0,
         actor_hidden: Sequence[int] = (256, 256), critic_hidden: Sequence[int] = (256, 256),
         activation: str = "relu", actor_lr: float = 1e-3, critic_lr: float = 1e-3,
         gamma: float = 0.98, tau: float = 0.005, batch_size: int = 256, buffer_size: int = 100_000,
         learning_starts: int = 1_000, noise: str = "gaussian", noise_sigma: float = 0.1,
         eval_every: int = 1_000, eval_episodes: int = 10, eval_info: Sequence[str] = (),
         eval_at_start: bool = False, log_every: int = 100, init_from: ACResult | None = None,
         device="auto", progress: bool | None = None) -> ACResult:
    """Train DDPG on ``env`` (flat Box observations and a bounded Box action space).

    ``noise`` is ``"gaussian"``, ``"ou"`` (Ornstein-Uhlenbeck, the thesis's choice) or ``"none"``, with
    ``noise_sigma`` in units of the action box's half-width: the standard deviation of Gaussian noise, or
    the per-step sigma of the OU process (whose stationary standard deviation is sigma / sqrt(2 theta),
    about 1.8 sigma for theta = 0.15). ``eval_every`` env steps
    (0: never) the deterministic policy plays ``eval_episodes`` episodes on a copy of the env; those
    steps are not counted in ``train_seconds``. One gradient step per env step after ``learning_starts``
    uniform-random steps, once the buffer holds ``batch_size`` transitions. ``eval_info`` names keys of
    the evaluation episodes' final ``info`` to average and record in
    ``history.eval_info`` (e.g. ``("is_success", "distance")`` for the reach tasks; nan where absent);
    ``eval_at_start`` adds an evaluation at step 0, before any training.

    ``init_from``: an earlier DDPG result whose four networks (actor, critic and both targets) are copied
    and trained further, instead of new ones: pre-training in one simulator and fine-tuning in another
    (thesis §7.4). The copies leave ``init_from`` untouched; the architecture arguments are then ignored
    (``config`` records ``init_from``'s), and the observation and action spaces must match the ones it was
    trained on. Only the weights carry over: the replay buffer and the Adam moments start afresh.
    """
    check_positive_int(total_steps=total_steps, batch_size=batch_size, buffer_size=buffer_size)
    check_nonneg_int(learning_starts=learning_starts, eval_every=eval_every, eval_episodes=eval_episodes)
    check_gamma(gamma), check_probability(tau=tau), check_positive(actor_lr=actor_lr, critic_lr=critic_lr)
    check_nonneg(noise_sigma=noise_sigma)
    env = make_env(env)
    obs_dim, act_dim, low, high = check_box_env(env, "ddpg")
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

    def update() -> tuple[torch.Tensor, torch.Tensor]:
        batch = to_tensors(buffer.sample(batch_size, rng), device)                    # line 8
        return ddpg_update(actor, critic, actor_targ, critic_targ, actor_opt, critic_opt, batch, gamma=gamma, tau=tau)

    @torch.no_grad()
    def act(obs: np.ndarray) -> np.ndarray:                                            # line 5
        a = actor(torch.from_numpy(obs).to(device)).cpu().numpy()
        return np.clip(a + half * explore(), low, high).astype(np.float32)

    return run_off_policy(
        "DDPG", env, seed=seed, total_steps=total_steps, learning_starts=learning_starts, buffer=buffer,
        act=act, update=update, on_reset=explore.reset, actor=actor, critic=critic, batch_size=batch_size,
        eval_every=eval_every, eval_episodes=eval_episodes, eval_info=eval_info, eval_at_start=eval_at_start,
        log_every=log_every, device=device, progress=progress,
        config=dict(**architecture, actor_lr=actor_lr, critic_lr=critic_lr, gamma=gamma, tau=tau, batch_size=batch_size,
                    learning_starts=learning_starts, noise=noise, noise_sigma=noise_sigma, updates_per_step=1,
                    init_from=None if init_from is None else init_from.config),
        extra={"actor_target": actor_targ, "critic_target": critic_targ})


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


# ----------------------------------------------------------------------------------------------------
# Shared by DDPG, TD3 and SAC
# ----------------------------------------------------------------------------------------------------

def check_box_env(env: gym.Env, name: str) -> tuple[int, int, np.ndarray, np.ndarray]:
    """``(obs_dim, act_dim, low, high)``; a clear error for anything else than Box -> Box."""
    if isinstance(env.action_space, gym.spaces.Discrete):
        raise ValueError(f"{name} needs a continuous (Box) action space, got {env.action_space}. "
                         "For Discrete actions use irl_course.deep.dqn.dqn or irl_course.deep.ppo.ppo.")
    if not isinstance(env.action_space, gym.spaces.Box) or len(env.action_space.shape) != 1:
        raise ValueError(f"{name} needs a one-dimensional Box action space, got {env.action_space}")
    if not isinstance(env.observation_space, gym.spaces.Box) or len(env.observation_space.shape) != 1:
        raise ValueError(f"{name} needs a flat Box observation space, got {env.observation_space}")
    low, high = box_bounds(env.action_space)
    return env.observation_space.shape[0], env.action_space.shape[0], low, high


def to_tensors(batch, device) -> tuple[torch.Tensor, ...]:
    """Replay batch -> ``(obs, actions, rewards, next_obs, 1 - terminated)`` float32 tensors."""
    return (torch.from_numpy(batch.obs).to(device), torch.from_numpy(batch.actions).to(device),
            torch.from_numpy(batch.rewards).to(device), torch.from_numpy(batch.next_obs).to(device),
            torch.from_numpy(1.0 - batch.terminated.astype(np.float32)).to(device))


def eval_env_copies(env: gym.Env, n: int) -> list[gym.Env]:
    """``n`` fresh copies of ``env`` for evaluation (from its spec when it has one)."""
    if env.spec is not None:
        return [gym.make(env.spec) for _ in range(n)]
    return [copy.deepcopy(env) for _ in range(n)]


def evaluate_actor(actor: nn.Module, envs: list[gym.Env], *, seed: int, deterministic: bool = True,
                   device="cpu") -> np.ndarray:
    """Returns of one episode per env, all envs stepped in lockstep with one batched forward pass."""
    return play_episodes(actor, envs, seed=seed, deterministic=deterministic, device=device)[0]


def play_episodes(actor: nn.Module, envs: list[gym.Env], *, seed: int, deterministic: bool = True,
                  device="cpu") -> tuple[np.ndarray, list[dict]]:
    """:func:`evaluate_actor`, also returning each episode's final ``info`` dict."""
    policy = ActorPolicy(actor, deterministic=deterministic, device=device)
    obs = np.stack([e.reset(seed=seed + i)[0] for i, e in enumerate(envs)]).astype(np.float32)
    returns, done = np.zeros(len(envs)), np.zeros(len(envs), dtype=bool)
    final_infos: list[dict] = [{} for _ in envs]
    while not done.all():
        actions = policy(obs)
        for i, e in enumerate(envs):
            if done[i]:
                continue
            o, r, term, trunc, final_infos[i] = e.step(actions[i])
            returns[i] += r
            obs[i] = o
            done[i] = term or trunc
    return returns, final_infos


def run_off_policy(name: str, env: gym.Env, *, seed: int, total_steps: int, learning_starts: int,
                   buffer: ReplayBuffer, act, update, on_reset, actor: nn.Module, critic: nn.Module,
                   eval_every: int, eval_episodes: int, log_every: int, device, progress,
                   config: dict, extra: dict, batch_size: int, logged=None, eval_info: Sequence[str] = (),
                   eval_at_start: bool = False) -> ACResult:
    """The interaction loop shared by DDPG, TD3 and SAC (Algorithm 3, lines 3-7, then ``update``).

    ``act(obs) -> action`` explores, ``update() -> (critic_loss, actor_loss)`` does one gradient step,
    ``on_reset()`` runs at every episode start, ``logged()`` returns extra ``(alpha, entropy)``,
    ``eval_info`` names final-``info`` keys to average over each evaluation's episodes; ``eval_at_start``
    also evaluates before the first step. ``update`` runs by one rule for all three algorithms,
    :func:`update_due`: after the ``learning_starts`` random steps and once the buffer holds ``batch_size``
    transitions. Evaluation copies of the env are closed at the end, also on errors.
    """
    check_positive_int(total_steps=total_steps, log_every=log_every), check_nonneg_int(learning_starts=learning_starts)
    if eval_every > 0:
        check_positive_int(eval_episodes=eval_episodes)   # 0 episodes would record NaN means
    if batch_size < 1 or buffer.capacity < batch_size:
        raise ValueError(f"need 1 <= batch_size <= buffer_size, got batch_size={batch_size} and "
                         f"buffer_size={buffer.capacity}: a smaller buffer never holds one batch, so nothing "
                         "would be learned")
    if eval_at_start and eval_every <= 0:
        raise ValueError("eval_at_start=True needs evaluations: set eval_every > 0")
    env.action_space.seed(seed)
    obs, _ = env.reset(seed=seed)
    obs = np.asarray(obs, dtype=np.float32)
    on_reset()
    eval_envs = eval_env_copies(env, eval_episodes) if eval_every > 0 else []
    ep_steps, ep_returns, ev_steps, ev_mean, ev_std = [], [], [], [], []
    ev_info: dict[str, list] = {k: [] for k in eval_info}
    logs: dict[str, list] = {k: [] for k in ("step", "critic", "actor", "alpha", "entropy")}
    ep_ret = 0.0
    clocks = {"eval_wall": 0.0, "eval_cpu": 0.0}

    def evaluate(t: int) -> None:   # deterministic policy, fixed seeds; its time is not training time
        e0, c0 = time.perf_counter(), time.process_time()
        returns, infos = play_episodes(actor, eval_envs, seed=EVAL_SEED, device=device)
        ev_steps.append(t), ev_mean.append(returns.mean()), ev_std.append(returns.std())
        for k in eval_info:
            ev_info[k].append(np.mean([float(i.get(k, np.nan)) for i in infos]))
        clocks["eval_wall"] += time.perf_counter() - e0
        clocks["eval_cpu"] += time.process_time() - c0

    start, cpu_start = time.perf_counter(), time.process_time()
    bar = progress_bar(total=total_steps, desc=name, disable=None if progress is None else not progress)
    try:
        if eval_every > 0 and eval_at_start:
            evaluate(0)
        for t in range(1, total_steps + 1):                                  # lines 3-4
            a = env.action_space.sample() if t <= learning_starts else act(obs)
            next_obs, r, terminated, truncated, _ = env.step(a)              # line 6
            next_obs = np.asarray(next_obs, dtype=np.float32)
            buffer.add(obs, a, r, next_obs, terminated)                      # line 7 (terminated only, not truncated)
            ep_ret += float(r)
            if terminated or truncated:
                ep_steps.append(t), ep_returns.append(ep_ret)
                bar.set_postfix(ret=ep_ret)
                obs, _ = env.reset()
                obs, ep_ret = np.asarray(obs, dtype=np.float32), 0.0
                on_reset()
            else:
                obs = next_obs
            if update_due(t, len(buffer), learning_starts=learning_starts, batch_size=batch_size):
                critic_loss, actor_loss = update()
                if t % log_every == 0:
                    logs["step"].append(t), logs["critic"].append(critic_loss.item())
                    logs["actor"].append(actor_loss.item())
                    alpha, entropy = logged() if logged is not None else (0.0, float("nan"))
                    logs["alpha"].append(alpha), logs["entropy"].append(entropy)
            if eval_every > 0 and (t % eval_every == 0 or t == total_steps):
                evaluate(t)
            bar.update(1)
    finally:
        train_time = time.perf_counter() - start - clocks["eval_wall"]
        cpu_time = time.process_time() - cpu_start - clocks["eval_cpu"]
        bar.close()
        for e in eval_envs:
            e.close()
    history = ACHistory(np.array(ep_steps), np.array(ep_returns), np.array(ev_steps), np.array(ev_mean),
                        np.array(ev_std), np.array(logs["step"]), np.array(logs["critic"]),
                        np.array(logs["actor"]), np.array(logs["alpha"]), np.array(logs["entropy"]),
                        {k: np.array(v) for k, v in ev_info.items()})
    return ACResult(name, actor, critic, ActorPolicy(actor, deterministic=True, device=device),
                    ActorPolicy(actor, deterministic=False, device=device), history, train_time, cpu_time, total_steps,
                    config, extra)


def update_due(t: int, stored: int, *, learning_starts: int, batch_size: int) -> bool:
    """Whether env step ``t`` (1-based) is followed by a gradient step, for DDPG, TD3 and SAC alike.

    Not during the ``learning_starts`` uniform-random steps (Algorithm 3's buffer warm-up), and not before
    the buffer holds ``stored >= batch_size`` transitions: a minibatch drawn with replacement from fewer
    would repeat transitions and overfit the first few. So the first update follows step
    ``max(learning_starts + 1, batch_size)``.
    """
    return t > learning_starts and stored >= batch_size


def first_step_reaching(history: ACHistory, threshold: float) -> int | None:
    """The first evaluation step whose mean return is ``>= threshold`` (None if never)."""
    hits = np.flatnonzero(history.eval_mean >= threshold)
    return int(history.eval_steps[hits[0]]) if hits.size else None


"""The off-policy machinery DDPG, TD3 and SAC share (chapter 05), and the best-policy snapshot DQN uses too.

:func:`run_off_policy` is the interaction loop of Algorithm 3 (thesis §3.3.1): act, step, store, and after
the warm-up one gradient step per env step, or per ``train_every`` env steps (:func:`update_due`), with a deterministic evaluation every
``eval_every`` steps. Each trainer passes in only what differs: how it explores (``act``) and how it
learns from a minibatch (``update``).

Evaluation seeds, the rule of every trainer in the course (:func:`~irl_course.utils.envs.training_eval_seed`):

* **training evaluations** (which draw the learning curve and choose the best policy) reset evaluation
  episode ``i`` with ``eval_seed + i``, by default ``seed + EVAL_SEED + i``: a set per training seed, the
  same at every evaluation of the run. Pass one ``eval_seed`` to several runs to evaluate them all on the
  same starts (chapter 10 does, for the pre-trained and the from-scratch arm);
* **held-out evaluations** (:func:`evaluate_heldout`, which judge a policy) use ``HELDOUT_SEED + i``,
  a range no training evaluation reaches as long as ``seed + EVAL_SEED + eval_episodes <= HELDOUT_SEED``,
  so a policy picked as best is never scored on the episodes that picked it.

The training env itself is reset once with ``seed`` and then runs on from its own random state.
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

from irl_course.deep.actor_critic_nets import ActorPolicy, box_bounds, freeze
from irl_course.deep.buffers import ReplayBuffer
from irl_course.utils.envs import (EVAL_SEED, HELDOUT_SEED, evaluate, evaluate_heldout, make_env,  # noqa: F401
                                   play_lockstep, training_eval_seed)
from irl_course.utils.history import TrainingHistory
from irl_course.utils.progress import progress as progress_bar
from irl_course.utils.validation import check_nonneg_int, check_positive_int

# Kept for old imports: every trainer's history is now the one TrainingHistory (irl_course.utils.history).
ACHistory = TrainingHistory


@dataclass
class ACResult:
    """What an actor-critic run learned: networks, a ``policy`` and the ``history``."""

    algorithm: str
    actor: nn.Module
    critic: nn.Module
    policy: ActorPolicy                     # deterministic; ``stochastic_policy`` samples
    stochastic_policy: ActorPolicy
    history: TrainingHistory                # logs: "log_steps", "critic_loss", "actor_loss", "alpha", "entropy"
    train_seconds: float                    # wall-clock of the training loop, without evaluations
    cpu_seconds: float                      # CPU time of this process over the same loop (less noisy when shared)
    total_steps: int
    config: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)   # e.g. SAC v1's value network, target networks
    best_actor: nn.Module | None = None     # a frozen copy of the actor at ``history.best_eval_step``
    best_policy: ActorPolicy | None = None  # its deterministic policy (None without evaluations)

    @property
    def steps_per_second(self) -> float:
        return self.total_steps / max(self.train_seconds, 1e-9)


class BestSnapshot:
    """A frozen copy of a network, taken at the evaluation with the highest mean return so far.

    ``offer(step, mean, module)`` after each evaluation; a tie keeps the *later* copy. RL Zoo's
    ``EvalCallback`` keeps the earlier one, but where the return has a ceiling (CartPole's 500) many
    evaluations tie at it, and the earliest is the least trained: kept that way, TRPO's best policy was solved
    on 3 of 5 held-out checks against its final policy's 5 of 5 (benchmarks/vs_sb3.py). A NaN mean (a diverged evaluation) is kept only while nothing better was offered:
    the first finite mean replaces it, and a NaN never replaces a number. The copy is in eval mode with
    ``requires_grad`` off, so training the live network further leaves it untouched.
    """

    def __init__(self):
        self.step: int | None = None
        self.mean = float("nan")
        self.module: nn.Module | None = None

    def offer(self, step: int, mean: float, module: nn.Module) -> bool:
        mean = float(mean)
        if self.module is not None and not (mean >= self.mean or (np.isnan(self.mean) and not np.isnan(mean))):
            return False
        self.step, self.mean = int(step), mean
        self.module = copy.deepcopy(module).eval()
        freeze(self.module)
        return True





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
    """:func:`evaluate_actor`, also returning each episode's final ``info`` dict
    (:func:`~irl_course.utils.envs.play_lockstep` with the actor's policy)."""
    return play_lockstep(ActorPolicy(actor, deterministic=deterministic, device=device), envs, seed=seed)


def run_off_policy(name: str, env: gym.Env, *, seed: int, total_steps: int, learning_starts: int,
                   buffer: ReplayBuffer, act, update, on_reset, actor: nn.Module, critic: nn.Module,
                   eval_every: int, eval_episodes: int, log_every: int, device, progress,
                   config: dict, extra: dict, batch_size: int, logged=None, eval_info: Sequence[str] = (),
                   eval_at_start: bool = False, eval_seed: int | None = None, train_every: int = 1) -> ACResult:
    """The interaction loop shared by DDPG, TD3 and SAC (Algorithm 3, lines 3-7, then ``update``).

    ``act(obs) -> action`` explores, ``update() -> (critic_loss, actor_loss)`` does one gradient step,
    ``on_reset()`` runs at every episode start, ``logged()`` returns extra ``(alpha, entropy)``,
    ``eval_info`` names final-``info`` keys to average over each evaluation's episodes; ``eval_at_start``
    also evaluates before the first step; evaluation episode i resets with ``eval_seed + i`` (default
    ``seed + EVAL_SEED + i``). After each evaluation a better mean return than any before
    replaces the result's ``best_actor`` / ``best_policy`` (:class:`BestSnapshot`). ``update`` runs by one
    rule for all three algorithms,
    :func:`update_due`: after the ``learning_starts`` random steps and once the buffer holds ``batch_size``
    transitions, at every ``train_every``-th env step. Evaluation copies of the env are closed at the end, also on errors.
    """
    check_positive_int(total_steps=total_steps, log_every=log_every, train_every=train_every)
    check_nonneg_int(learning_starts=learning_starts)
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
    first_eval_seed = training_eval_seed(seed, eval_seed)
    config = {**config, "eval_seed": first_eval_seed}
    ep_steps, ep_returns, ev_steps, ev_returns = [], [], [], []
    ev_info: dict[str, list] = {k: [] for k in eval_info}
    logs: dict[str, list] = {k: [] for k in ("step", "critic", "actor", "alpha", "entropy")}
    ep_ret = 0.0
    clocks = {"eval_wall": 0.0, "eval_cpu": 0.0}

    best = BestSnapshot()

    def evaluate(t: int) -> None:   # deterministic policy, fixed seeds; its time is not training time
        e0, c0 = time.perf_counter(), time.process_time()
        returns, infos = play_episodes(actor, eval_envs, seed=first_eval_seed, device=device)
        ev_steps.append(t), ev_returns.append(returns)
        best.offer(t, returns.mean(), actor)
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
            if update_due(t, len(buffer), learning_starts=learning_starts, batch_size=batch_size,
                          train_every=train_every):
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
    history = TrainingHistory(
        ep_steps, ep_returns, ev_steps, np.array(ev_returns, dtype=float).reshape(len(ev_steps), eval_episodes),
        best_eval_step=best.step, best_eval_mean=best.mean,
        logs={"log_steps": np.array(logs["step"]), "critic_loss": np.array(logs["critic"]),
              "actor_loss": np.array(logs["actor"]), "alpha": np.array(logs["alpha"]),
              "entropy": np.array(logs["entropy"])},
        eval_info={k: np.array(v) for k, v in ev_info.items()})
    best_policy = None if best.module is None else ActorPolicy(best.module, deterministic=True, device=device)
    return ACResult(name, actor, critic, ActorPolicy(actor, deterministic=True, device=device),
                    ActorPolicy(actor, deterministic=False, device=device), history, train_time, cpu_time, total_steps,
                    config, extra, best.module, best_policy)


def update_due(t: int, stored: int, *, learning_starts: int, batch_size: int, train_every: int = 1) -> bool:
    """Whether env step ``t`` (1-based) is followed by a gradient step, for DDPG, TD3 and SAC alike.

    Not during the ``learning_starts`` uniform-random steps (Algorithm 3's buffer warm-up), and not before
    the buffer holds ``stored >= batch_size`` transitions: a minibatch drawn with replacement from fewer
    would repeat transitions and overfit the first few. So the first update follows step
    ``max(learning_starts + 1, batch_size)``. With ``train_every = k > 1`` only every k-th env step
    (``t % k == 0``) is followed by one: 1/k gradient steps per env step (SB3's ``train_freq``), k times
    fewer backward passes, which is where DDPG spends most of its time.
    """
    return t > learning_starts and stored >= batch_size and t % train_every == 0


def first_step_reaching(history: TrainingHistory, threshold: float) -> int | None:
    """The first evaluation step whose mean return is ``>= threshold`` (None if never)."""
    return history.first_step_reaching(threshold)


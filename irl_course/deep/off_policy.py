"""The plain helpers DDPG, TD3 and SAC share (chapter 05), and the best-policy snapshot DQN uses too.

Each of :func:`~irl_course.deep.ddpg.ddpg`, :func:`~irl_course.deep.td3.td3` and :func:`~irl_course.deep.sac.sac`
holds its own act-step-store-update loop (Algorithm 3, thesis §3.3.1). What they share lives here: the rule for
when a gradient step follows an env step (:func:`update_due`), the checks of the loop's settings
(:func:`check_off_policy_run`), the minibatch as tensors (:func:`to_tensors`), the training evaluations and the
best actor they saw (:class:`Evaluations`, :class:`BestSnapshot`), and the result (:class:`ACResult`,
:func:`off_policy_result`).

Evaluation seeds, the rule of every trainer in the course (:func:`~irl_course.utils.envs.training_eval_seed`):

* **training evaluations** (which draw the learning curve and choose the best policy) reset evaluation
  episode ``i`` with ``eval_seed + i``, by default ``seed + EVAL_SEED + i``: a set per training seed, the
  same at every evaluation of the run. Pass one ``eval_seed`` to several runs to evaluate them all on the
  same starts (chapter 10 does, for the pre-trained and the from-scratch arm);
* **held-out evaluations** (:func:`irl_course.evaluate_policy` at its default seed, which judge a policy) use
  ``HELDOUT_SEED + i``, a range no training evaluation reaches as long as
  ``seed + EVAL_SEED + eval_episodes <= HELDOUT_SEED``, so a policy picked as best is never scored on the
  episodes that picked it.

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
from irl_course.deep.saving import save_result_policy
from irl_course.utils.envs import EVAL_SEED, HELDOUT_SEED, evaluate_policy, play_lockstep, training_eval_seed  # noqa: F401
from irl_course.utils.history import TrainingHistory
from irl_course.utils.validation import check_nonneg_int, check_positive_int


@dataclass
class ACResult:
    """What a DDPG, TD3 or SAC run learned: networks, a ``policy`` and the ``history``.

    ``best_policy`` is the deterministic policy of ``best_actor``, a frozen copy of the actor at
    ``history.best_eval_step``, the training evaluation with the highest mean return (of tied ones the last). It
    is there whenever the run evaluated (``eval_every > 0``, the default; the final actor is always evaluated
    too) and ``None`` with ``eval_every=0``. ``save(path)`` writes ``policy`` (``best=True``: ``best_policy``)
    to one file that :func:`irl_course.deep.load_policy` reads back.
    """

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
    eval_cpu_seconds: float = 0.0           # CPU time of the training evaluations

    @property
    def steps_per_second(self) -> float:
        return self.total_steps / max(self.train_seconds, 1e-9)

    def save(self, path, *, best: bool = False):
        """Write ``policy`` (or ``best_policy``) to ``path``: :func:`irl_course.deep.saving.save_policy`."""
        return save_result_policy(self, path, best=best, trainer=self.algorithm, config=self.config)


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


def check_off_policy_run(*, total_steps: int, learning_starts: int, batch_size: int, buffer_size: int,
                         eval_every: int, eval_episodes: int, eval_at_start: bool, log_every: int,
                         train_every: int) -> None:
    """The checks DDPG, TD3 and SAC make on the settings of their loop; a ``ValueError`` names the first bad one."""
    check_positive_int(total_steps=total_steps, log_every=log_every, train_every=train_every)
    check_nonneg_int(learning_starts=learning_starts)
    if eval_every > 0:
        check_positive_int(eval_episodes=eval_episodes)   # 0 episodes would record NaN means
    if batch_size < 1 or buffer_size < batch_size:
        raise ValueError(f"need 1 <= batch_size <= buffer_size, got batch_size={batch_size} and "
                         f"buffer_size={buffer_size}: a smaller buffer never holds one batch, so nothing "
                         "would be learned")
    if eval_at_start and eval_every <= 0:
        raise ValueError("eval_at_start=True needs evaluations: set eval_every > 0")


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


class Evaluations:
    """The training evaluations of one DDPG / TD3 / SAC run, and the best actor they saw.

    ``due(t)``: every ``every`` env steps and at the last one (``every = 0``: never). ``run(t, actor)``
    plays one deterministic episode in each of ``episodes`` copies of ``env`` (episode i reset with
    ``eval_seed + i``, :func:`~irl_course.utils.envs.training_eval_seed`), records the returns and the
    mean of the final-``info`` keys ``info_keys``, and offers ``actor`` to a :class:`BestSnapshot`.
    ``wall`` / ``cpu`` add up the seconds spent evaluating, so that the trainer can leave them out of its
    training time. ``close()`` closes the copies.
    """

    def __init__(self, env: gym.Env, *, every: int, episodes: int, total_steps: int, seed: int,
                 eval_seed: int | None, info_keys: Sequence[str] = (), device="cpu"):
        self.every, self.episodes, self.total_steps, self.device = int(every), int(episodes), int(total_steps), device
        self.seed = training_eval_seed(seed, eval_seed)
        self.envs = eval_env_copies(env, episodes) if every > 0 else []
        self.info_keys = tuple(info_keys)
        self.steps, self.returns = [], []
        self.info: dict[str, list] = {k: [] for k in self.info_keys}
        self.best = BestSnapshot()
        self.wall = self.cpu = 0.0

    def due(self, t: int) -> bool:
        return self.every > 0 and (t % self.every == 0 or t == self.total_steps)

    def run(self, t: int, actor: nn.Module) -> None:
        wall, cpu = time.perf_counter(), time.process_time()
        returns, infos = play_episodes(actor, self.envs, seed=self.seed, device=self.device)
        self.steps.append(t), self.returns.append(returns)
        self.best.offer(t, returns.mean(), actor)
        for k in self.info_keys:
            self.info[k].append(np.mean([float(i.get(k, np.nan)) for i in infos]))
        self.wall += time.perf_counter() - wall
        self.cpu += time.process_time() - cpu

    def close(self) -> None:
        for e in self.envs:
            e.close()


# What DDPG, TD3 and SAC log every ``log_every`` env steps (when that step took a gradient step).
LOG_KEYS = ("log_steps", "critic_loss", "actor_loss", "alpha", "entropy")


def off_policy_result(name: str, *, actor: nn.Module, critic: nn.Module, episode_steps: list, episode_returns: list,
                      logs: dict[str, list], evaluations: Evaluations, train_seconds: float, cpu_seconds: float,
                      total_steps: int, config: dict, extra: dict, device) -> ACResult:
    """The :class:`ACResult` of a finished DDPG / TD3 / SAC run: its history, policies and best snapshot."""
    history = TrainingHistory(
        episode_steps, episode_returns, evaluations.steps,
        np.array(evaluations.returns, dtype=float).reshape(len(evaluations.steps), evaluations.episodes),
        best_eval_step=evaluations.best.step, best_eval_mean=evaluations.best.mean,
        logs={k: np.array(v) for k, v in logs.items()},
        eval_info={k: np.array(v) for k, v in evaluations.info.items()})
    best = evaluations.best.module
    return ACResult(name, actor, critic, ActorPolicy(actor, deterministic=True, device=device),
                    ActorPolicy(actor, deterministic=False, device=device), history, train_seconds, cpu_seconds,
                    total_steps, {**config, "eval_seed": evaluations.seed}, extra, best,
                    None if best is None else ActorPolicy(best, deterministic=True, device=device),
                    evaluations.cpu)


def first_step_reaching(history: TrainingHistory, threshold: float) -> int | None:
    """The first evaluation step whose mean return is ``>= threshold`` (None if never)."""
    return history.first_step_reaching(threshold)


"""What VPG, TRPO and PPO share: vector envs, rollout collection, the learned policy, the result.

Each algorithm module (``vpg.py``, ``trpo.py``, ``ppo.py``) reads top to bottom as its own update
rule; the loop that plays the current policy in ``n_envs`` environment copies and fills a
:class:`~irl_course.deep.rollout_buffer.RolloutBuffer` is the same for all three and lives here.

Evaluation seeds (the rule chapter 05's off-policy trainers follow too):

* **training evaluations**, every ``eval_every`` env steps, reset evaluation episode ``i`` with
  ``eval_seed + i``, by default ``seed + 10_000 + i`` (GAIL: ``seed + 50_000 + i``, away from the expert
  demonstrations' 10_000 .. 10_024): :func:`~irl_course.utils.envs.training_eval_seed`. They draw the
  learning curve and choose ``result.best_policy``, the policy of the evaluation with the highest mean
  return (of tied ones, the last).
* **held-out evaluations** (:func:`irl_course.evaluate_policy` at its default seed), which judge a trained
  policy, reset episode ``i``
  with ``HELDOUT_SEED + i`` = 1_000_000 + i, which no training evaluation reaches while
  ``seed + 50_000 + eval_episodes <= 1_000_000``: a best policy is never scored on the episodes that chose it.
"""

from __future__ import annotations

import copy
import inspect
import time
from dataclasses import dataclass, field
from typing import Any, Callable

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces
from torch import nn

from irl_course.deep.distributions import PGPolicy, check_spaces  # noqa: F401 (PGPolicy: re-exported)
from irl_course.deep.nets import make_adam as _make_adam
from irl_course.deep.normalization import ObsNormalizer, RewardScaler
from irl_course.deep.rollout_buffer import RolloutBuffer
from irl_course.deep.saving import save_result_policy
from irl_course.utils.envs import (  # noqa: F401
    HELDOUT_SEED,
    evaluate_policy,
    make_env,  # HELDOUT_SEED: re-exported
    play_lockstep,
)
from irl_course.utils.history import TrainingHistory


def make_vector_env(env, n_envs: int, *, algorithm: str = "this algorithm") -> gym.vector.VectorEnv:
    """A ``SyncVectorEnv`` of ``n_envs`` copies, in NEXT_STEP autoreset mode (the buffer relies on it).

    ``env`` is a Gymnasium id, a zero-argument factory, or a ready ``VectorEnv`` (which must use
    NEXT_STEP autoreset). A single ``gym.Env`` instance cannot be copied, so it is only accepted with
    ``n_envs=1``.
    """
    if isinstance(n_envs, bool) or not isinstance(n_envs, (int, np.integer)) or n_envs < 1:
        raise ValueError(f"n_envs must be a positive integer, got {n_envs!r}")
    if isinstance(env, gym.vector.VectorEnv):
        mode = env.metadata.get("autoreset_mode")
        if mode != gym.vector.AutoresetMode.NEXT_STEP:
            raise ValueError(f"{algorithm} needs a vector env with autoreset_mode NEXT_STEP, got {mode}")
        envs = env
    elif isinstance(env, gym.Env):
        if n_envs != 1:
            raise ValueError("pass a Gymnasium id or a factory to train on several env copies; an env instance "
                             "can only be used with n_envs=1")
        envs = gym.vector.SyncVectorEnv([lambda: env], autoreset_mode=gym.vector.AutoresetMode.NEXT_STEP)
    else:
        envs = gym.vector.SyncVectorEnv([lambda: make_env(env)] * int(n_envs),
                                        autoreset_mode=gym.vector.AutoresetMode.NEXT_STEP)
    check_spaces(envs.single_observation_space, envs.single_action_space, algorithm=algorithm)
    return envs


def single_env(eval_env, train_env) -> gym.Env:
    """The env for evaluations: ``eval_env`` if given, else a fresh copy made from the training id / factory."""
    if eval_env is not None:
        return make_env(eval_env)
    if isinstance(train_env, (gym.Env, gym.vector.VectorEnv)):
        raise ValueError("evaluating while training on an env instance would disturb it: pass eval_env= "
                         "(a Gymnasium id, a factory or another env)")
    return make_env(train_env)


def check_finite(what: str, array: np.ndarray, step: int) -> None:
    """Stop with a clear message when an environment produces NaN or infinite numbers."""
    if not np.all(np.isfinite(array)):
        bad = np.unique(np.argwhere(~np.isfinite(array.reshape(array.shape[0], -1)))[:, 0])
        raise FloatingPointError(f"the environment returned non-finite {what} (NaN or inf) at env step {step}, "
                                 f"in vector-env copies {bad.tolist()}: {array[bad]}")


@dataclass
class PolicyGradientResult:
    """What VPG / TRPO / PPO return.

    ``policy(obs, deterministic=True)`` maps one observation (or a batch) to an env action:
    deterministic uses the distribution's mode (argmax, or the Gaussian mean, clipped to the bounds).
    ``history`` is the course's :class:`~irl_course.utils.history.TrainingHistory`: per finished training
    episode ``episode_steps`` and ``episode_returns``; per evaluation ``eval_steps``, ``eval_returns``
    (evaluations x episodes) and ``eval_mean``; ``best_eval_step`` / ``best_eval_mean``, the evaluation
    with the highest mean return (None and NaN without evaluations); and in its ``logs``, per update
    ``steps``, ``policy_loss``, ``value_loss``, ``entropy``, ``approx_kl`` (and the algorithm's own
    diagnostics), read as ``history["policy_loss"]``.

    ``policy`` is the policy at the end of training (a :class:`PGPolicy`). ``best_policy`` is a frozen copy of
    the policy at ``best_eval_step``, the training evaluation with the highest mean return (of tied ones the
    last). It is there whenever the run evaluated (``eval_every > 0``; the final policy is always evaluated
    too, so one evaluation suffices) and ``None`` when evaluation is off, the default. Judge either with
    :func:`irl_course.evaluate_policy`, whose default seeds no training evaluation uses.

    ``save(path)`` writes ``policy`` (``best=True``: ``best_policy``) to one file that
    :func:`irl_course.deep.load_policy` reads back.
    """

    policy: Callable[..., Any]
    actor: nn.Module
    critic: nn.Module
    obs_normalizer: ObsNormalizer | None
    history: TrainingHistory
    train_seconds: float = 0.0
    env_steps: int = 0
    info: dict = field(default_factory=dict)
    best_policy: Callable[..., Any] | None = None
    algorithm: str = ""                     # "VPG", "TRPO" or "PPO"
    cpu_seconds: float = 0.0                # CPU time of this process over training, evaluations excluded
    eval_cpu_seconds: float = 0.0           # CPU time of the evaluations (the final one included)

    def save(self, path, *, best: bool = False):
        """Write ``policy`` (or ``best_policy``) to ``path``: :func:`irl_course.deep.saving.save_policy`."""
        return save_result_policy(self, path, best=best, trainer=self.algorithm, config={})


def make_policy_fn(actor: nn.Module, obs_normalizer: ObsNormalizer | None, device: torch.device) -> PGPolicy:
    """``policy(obs, deterministic=True) -> action`` for one observation or a batch (:class:`PGPolicy`)."""
    return PGPolicy(actor, obs_normalizer, device)


def frozen_policy(actor: nn.Module, obs_normalizer: ObsNormalizer | None, device: torch.device) -> PGPolicy:
    """:func:`make_policy_fn` on copies of ``actor`` and ``obs_normalizer`` as they are now: training on
    changes neither."""
    actor = copy.deepcopy(actor).eval().requires_grad_(False)
    return make_policy_fn(actor, copy.deepcopy(obs_normalizer), device)


class Collector:
    """Plays the current policy in the vector env and fills a :class:`RolloutBuffer`.

    Keeps the env's state between rollouts (the last observation, which copies are about to autoreset,
    the running episode returns) so that a rollout can end mid-episode and the next one continues it.
    """

    def __init__(self, envs: gym.vector.VectorEnv, n_steps: int, *, seed: int, device: torch.device,
                 normalize_obs: bool = False, normalize_reward: bool = False, gamma: float = 0.99):
        self.envs, self.n_steps, self.device = envs, n_steps, device
        self.n_envs = envs.num_envs
        obs_space, act_space = envs.single_observation_space, envs.single_action_space
        self.discrete = isinstance(act_space, spaces.Discrete)
        act_shape = () if self.discrete else act_space.shape
        self.buffer = RolloutBuffer(n_steps, self.n_envs, obs_space.shape[0], act_shape,
                                    act_dtype=np.int64 if self.discrete else np.float32)
        # the observations as the env returned them, row by row (``buffer.obs`` holds them normalised with the
        # statistics of the moment each was collected); GAIL's discriminator normalises them all alike
        self.raw_rows = np.zeros((n_steps, self.n_envs, obs_space.shape[0]), dtype=np.float32)
        self.obs_normalizer = ObsNormalizer(obs_space.shape) if normalize_obs else None
        self.reward_scaler = RewardScaler(self.n_envs, gamma) if normalize_reward else None
        envs.action_space.seed(seed)
        self.raw_obs, _ = envs.reset(seed=seed)  # seeds copy i with seed + i
        check_finite("observations", np.asarray(self.raw_obs, dtype=np.float64), 0)
        self.autoreset = np.zeros(self.n_envs, dtype=bool)  # the next step of these copies is a reset step
        self.ep_return = np.zeros(self.n_envs)
        self.ep_steps, self.ep_returns = [], []
        self.total_steps = 0

    def _normalized(self, raw: np.ndarray, valid: np.ndarray | None) -> np.ndarray:
        """``raw`` normalised; first the statistics learn from its ``valid`` rows (None: no update)."""
        if self.obs_normalizer is None:
            return raw.astype(np.float32)
        if valid is not None:
            self.obs_normalizer.update(raw, valid)
        return self.obs_normalizer(raw)

    def collect(self, actor: nn.Module, critic: nn.Module) -> RolloutBuffer:
        """One rollout of ``n_steps`` vector steps; then compute ``last_values`` for bootstrapping."""
        buf = self.buffer
        buf.reset()
        for t in range(self.n_steps):
            self.raw_rows[t] = self.raw_obs
            valid = ~self.autoreset  # NEXT_STEP: a step right after an episode end only resets the copy
            obs = self._normalized(self.raw_obs, valid)  # so its row (the old episode's s_T) is not learned from
            with torch.no_grad():
                x = torch.as_tensor(obs, device=self.device)
                dist = actor(x)
                action = dist.sample()
                log_prob = dist.log_prob(action).cpu().numpy()
                value = critic(x).squeeze(-1).cpu().numpy()
            action = action.cpu().numpy()
            raw_next, reward, terminated, truncated, _ = self.envs.step(actor.to_env(action))
            self.total_steps += self.n_envs
            raw_next = np.asarray(raw_next)
            check_finite("observations", raw_next.astype(np.float64), self.total_steps)
            check_finite("rewards", np.asarray(reward, dtype=np.float64), self.total_steps)
            reward = np.where(valid, reward, 0.0)
            self._track_episodes(reward, terminated | truncated, valid)
            learn_reward = (reward if self.reward_scaler is None
                            else self.reward_scaler(reward, terminated | truncated, valid))
            buf.add(obs, action, log_prob, value, learn_reward, terminated, truncated, valid)
            self.raw_obs, self.autoreset = raw_next, terminated | truncated
        obs = self._normalized(self.raw_obs, None)
        with torch.no_grad():
            self.last_values = critic(torch.as_tensor(obs, device=self.device)).squeeze(-1).cpu().numpy()
        return buf

    def _track_episodes(self, reward, done, valid) -> None:
        self.ep_return += reward
        for i in np.flatnonzero(done & valid):
            self.ep_steps.append(self.total_steps)
            self.ep_returns.append(self.ep_return[i])
            self.ep_return[i] = 0.0


class Evaluator:
    """Deterministic evaluation every ``every`` env steps (its time is not counted as training time).

    Episode i of each evaluation resets with seed ``eval_seed + i`` (the trainers pass
    :func:`~irl_course.utils.envs.training_eval_seed`). With ``snapshot`` (a function
    returning a frozen copy of the current policy, e.g. ``lambda: frozen_policy(actor, normalizer, device)``)
    it keeps ``best_policy``: the copy taken at the evaluation with the highest mean return, as RL Zoo's
    ``EvalCallback`` keeps ``best_model``, except that a tie keeps the later copy (see ``BestSnapshot``).
    ``batched=True``: the policy also maps a batch of observations to a batch of actions, and the episodes
    are played side by side, one forward pass per step for all of them.
    """

    def __init__(self, eval_env, train_env, every: int, episodes: int, eval_seed: int,
                 snapshot: Callable[[], Callable] | None = None, *, batched: bool = False):
        self.every, self.episodes, self.eval_seed, self.snapshot = int(every), int(episodes), int(eval_seed), snapshot
        # batched=True (the trainers, whose policy functions take a batch of observations too): one env per
        # episode, stepped in lockstep with one batched forward pass per step (utils.envs.play_lockstep), as the
        # off-policy trainers evaluate, on the same episodes. An env *instance* passed as eval_env cannot be
        # copied safely (a PyBullet env shares its physics client), so it plays the episodes in turn.
        if every <= 0:
            self.envs = []
        elif not batched or isinstance(eval_env, (gym.Env, gym.vector.VectorEnv)):
            self.envs = [single_env(eval_env, train_env)]
        else:
            self.envs = [single_env(eval_env, train_env) for _ in range(self.episodes)]
        self.env = self.envs[0] if self.envs else None
        self.next_at, self.steps, self.returns, self.seconds, self.cpu_seconds = int(every), [], [], 0.0, 0.0
        self.best_step, self.best_return, self.best_policy = None, float("nan"), None

    def maybe(self, step: int, policy: Callable, *, force: bool = False) -> None:
        """Evaluate when ``step`` has reached the next evaluation point (or always with ``force``,
        unless this very step was already evaluated)."""
        if self.env is None or (step < self.next_at and not force) or (self.steps and self.steps[-1] == step):
            return
        start, cpu_start = time.perf_counter(), time.process_time()
        if len(self.envs) == self.episodes:     # the same episodes (env i reset with eval_seed + i), batched
            returns, _ = play_lockstep(policy, self.envs, seed=self.eval_seed)
        else:
            returns = evaluate_policy(policy, self.env, self.episodes, self.eval_seed, return_episode_returns=True)
        mean = float(np.mean(returns))
        self.steps.append(step)
        self.returns.append(returns)
        # a new highest mean (a tie keeps the later); a NaN stays best only until the first number (BestSnapshot)
        if self.best_step is None or mean >= self.best_return or (np.isnan(self.best_return) and not np.isnan(mean)):
            self.best_step, self.best_return = step, mean
            self.best_policy = None if self.snapshot is None else self.snapshot()
        self.seconds += time.perf_counter() - start
        self.cpu_seconds += time.process_time() - cpu_start
        while self.next_at <= step:
            self.next_at += self.every




def finish_history(logs: dict[str, list], collector: Collector, evaluator: Evaluator) -> TrainingHistory:
    """The run's :class:`TrainingHistory`: the collector's episodes, the evaluator's evaluations, ``logs``."""
    return TrainingHistory(collector.ep_steps, collector.ep_returns, evaluator.steps, evaluator.returns,
                           best_eval_step=evaluator.best_step, best_eval_mean=evaluator.best_return,
                           logs={k: np.asarray(v, dtype=np.float64) for k, v in logs.items()})


def fit_value_function(critic: nn.Module, optimizer: torch.optim.Optimizer, obs: torch.Tensor, returns: torch.Tensor,
                       *, epochs: int, batch_size: int, generator: torch.Generator) -> float:
    """Regress V_phi(s) on the return targets by minibatch MSE (Algorithm 2, line 7); the mean loss."""
    n = obs.shape[0]
    losses = []
    for _ in range(epochs):
        order = torch.randperm(n, generator=generator).to(obs.device)
        for lo in range(0, n, batch_size):
            idx = order[lo:lo + batch_size]
            loss = ((critic(obs[idx]).squeeze(-1) - returns[idx]) ** 2).mean()
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            losses.append(loss.detach())
    return float(torch.stack(losses).mean())


# keywords of ppo() / trpo() / vpg() that describe one run rather than the algorithm's settings
RUN_KEYWORDS = ("env", "total_steps", "seed", "eval_env", "eval_every", "eval_episodes", "eval_seed", "progress",
                "device")


def trainer_settings(trainer: Callable, overrides: dict, *, name: str) -> dict:
    """The settings of ``trainer`` (its keywords except :data:`RUN_KEYWORDS`, at the defaults of its own
    signature) with ``overrides`` applied: how gail() reuses PPO's and TRPO's settings without repeating
    them. A name ``trainer`` does not take raises ``TypeError`` listing those it does."""
    defaults = {k: p.default for k, p in inspect.signature(trainer).parameters.items() if k not in RUN_KEYWORDS}
    unknown = sorted(set(overrides) - set(defaults))
    if unknown:
        raise TypeError(f"{', '.join(unknown)}: not {name} settings; {name} takes {', '.join(sorted(defaults))}")
    return {**defaults, **overrides}


def make_adam(params, lr: float) -> torch.optim.Optimizer:
    """Adam with eps 1e-5 (as in the PPO reference code): :func:`irl_course.deep.nets.make_adam`."""
    return _make_adam(params, lr, eps=1e-5)

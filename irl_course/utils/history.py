"""One record of a training run, the same for every deep-RL and GAIL trainer of the course (chapters 03-07).

Whatever trained the policy (``dqn``, ``vpg`` / ``trpo`` / ``ppo``, ``ddpg`` / ``td3`` / ``sac``, ``gail``),
``result.history`` is a :class:`TrainingHistory` with the same names, shapes and meaning:

=======================  =====================================================================================
``episode_steps``        (E,) env step at which each training episode ended
``episode_returns``      (E,) its undiscounted return, exploration included
``eval_steps``           (K,) env step of each deterministic training evaluation
``eval_returns``         (K, n) the return of each of its ``n`` episodes (episode i reset with
                         ``eval_seed + i``, :func:`irl_course.utils.envs.training_eval_seed`)
``eval_mean``            (K,) their mean; ``eval_std`` their standard deviation
``best_eval_step``       the evaluation with the highest mean, of tied ones the last (``None`` without
                         evaluations): where ``result.best_policy`` was copied; ``best_eval_mean`` that mean
                         (NaN without). Every trainer evaluates its final policy too, so a run with
                         evaluations on always has one
``logs``                 the trainer's own diagnostics, e.g. DQN ``losses``, PPO ``policy_loss`` / ``approx_kl``,
                         SAC ``alpha``, GAIL ``d_acc_expert``; the docstring of each trainer lists its keys
``eval_info``            per evaluation, the mean of a final-``info`` key over its episodes (``ddpg(eval_info=...)``)
=======================  =====================================================================================

Read any of them as ``h["name"]`` (the common fields and the ``logs`` alike; ``list(h)`` names them all) or
the common ones and ``eval_info`` as ``h.name``. The IRL loops (LP IRL, apprenticeship learning, MaxEnt)
record per IRL *iteration*, not per env step, and keep their own histories.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np


def _as(values, dtype) -> np.ndarray:
    return np.asarray(values, dtype=dtype)


@dataclass(eq=False)
class TrainingHistory:
    episode_steps: np.ndarray
    episode_returns: np.ndarray
    eval_steps: np.ndarray
    eval_returns: np.ndarray
    best_eval_step: int | None = None
    best_eval_mean: float = float("nan")
    logs: dict[str, np.ndarray] = field(default_factory=dict)
    eval_info: dict[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self):
        self.episode_steps = _as(self.episode_steps, np.int64)
        self.episode_returns = _as(self.episode_returns, np.float64)
        self.eval_steps = _as(self.eval_steps, np.int64)
        self.eval_returns = _as(self.eval_returns, np.float64)
        if self.eval_returns.size == 0:
            self.eval_returns = self.eval_returns.reshape(len(self.eval_steps), 0)
        if self.eval_returns.ndim != 2 or len(self.eval_returns) != len(self.eval_steps):
            raise ValueError(f"eval_returns must be (evaluations, episodes) = ({len(self.eval_steps)}, n), "
                             f"got shape {self.eval_returns.shape}")
        if self.episode_steps.shape != self.episode_returns.shape:
            raise ValueError(f"episode_steps {self.episode_steps.shape} and episode_returns "
                             f"{self.episode_returns.shape} must have one entry per training episode")
        self.best_eval_step = None if self.best_eval_step is None else int(self.best_eval_step)
        self.best_eval_mean = float(self.best_eval_mean)
        clash = set(self.logs) & set(self.keys(logs=False))
        if clash:
            raise ValueError(f"logs may not reuse the names of the common fields: {sorted(clash)}")

    @property
    def eval_mean(self) -> np.ndarray:
        """(K,) mean return of each training evaluation (NaN for an evaluation without episodes)."""
        return self.eval_returns.mean(axis=1) if self.eval_returns.size else np.full(len(self.eval_steps), np.nan)

    @property
    def eval_std(self) -> np.ndarray:
        """(K,) standard deviation of the returns of each training evaluation."""
        return self.eval_returns.std(axis=1) if self.eval_returns.size else np.full(len(self.eval_steps), np.nan)

    @property
    def best_eval_return(self) -> float:
        """``best_eval_mean`` under a second name (the policy-gradient chapters' word)."""
        return self.best_eval_mean

    def first_step_reaching(self, threshold: float) -> int | None:
        """The env step of the first training evaluation whose mean reached ``threshold`` (None if none did)."""
        hits = np.flatnonzero(self.eval_mean >= threshold)
        return int(self.eval_steps[hits[0]]) if hits.size else None

    # --- read it like a dict, as chapter 04's code always has: h["eval_steps"], h["policy_loss"] ---
    _DERIVED = ("eval_mean", "eval_std", "best_eval_return")

    def keys(self, *, logs: bool = True) -> list[str]:
        names = [f.name for f in fields(self) if f.name not in ("logs", "eval_info")] + list(self._DERIVED)
        return names + (list(self.logs) if logs else [])

    def __getitem__(self, key: str):
        if key in self.logs:
            return self.logs[key]
        if key in self.keys(logs=False):
            return getattr(self, key)
        raise KeyError(f"{key!r}: this history has {', '.join(self.keys())}")

    def __iter__(self):
        return iter(self.keys())

    def __contains__(self, key: str) -> bool:
        return key in self.logs or key in self.keys(logs=False)

    def get(self, key: str, default=None):
        return self[key] if key in self else default

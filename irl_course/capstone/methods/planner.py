"""``rl_planner``: a reward w . phi solved by the trajectory optimiser from each evaluation start.

This is test-time optimisation with the exact model, from the "from above" initial guess, per evaluation
start: what an optimal agent does under the reward, the reference every learner is measured against - not a
learner itself. The IRL loops use the same optimiser as their solver (:func:`planner_solver`).
"""

from __future__ import annotations

import inspect
import time
from typing import Callable

import numpy as np

from irl_course.capstone.planner import Plan, plan_paths
from irl_course.capstone.protocol import GAMMA, N_EVAL, evaluate_paths, evaluation_starts, training_starts
from irl_course.robot.envs.meat_hook_task import MAX_STEPS, MeatHookTask, baseline_weights


def planner_solver(viapoints=2, starts=None, *, gamma: float = GAMMA, seed: int = 0,
                   **plan_kwargs) -> Callable[[np.ndarray], Plan]:
    """``solver(w) -> Plan`` for the IRL loops: the trajectory optimiser's paths from ``starts`` (default:
    :func:`training_starts`) under the reward w . phi; every call draws fresh CEM samples."""
    task = MeatHookTask(viapoints)
    starts = training_starts() if starts is None else np.asarray(starts, dtype=float)
    calls = [0]

    def solver(w):
        calls[0] += 1
        return plan_paths(task, starts, np.asarray(w, dtype=float), gamma=gamma, seed=seed + 7919 * calls[0],
                          **plan_kwargs)
    return solver


def plan_feature_expectations(plan: Plan) -> np.ndarray:
    """mu of a plan: the mean over its starts of sum_t gamma^t phi(s_{t+1}) (the env's convention)."""
    return plan.mu.mean(axis=0)


def run_rl_planner(viapoints=2, seed: int = 0, *, n_eval: int = N_EVAL, weights=None, **plan_kwargs) -> dict:
    """The hand-made reward (default: -(d_g + sum d_v), §8.2) optimised by the planner from the
    evaluation starts: how an optimal agent behaves under it."""
    task = MeatHookTask(viapoints)
    w = baseline_weights(task.n) if weights is None else task.check_weights(weights)
    t0 = time.perf_counter()
    plan = plan_paths(task, evaluation_starts(seed, n_eval, viapoints), w, gamma=GAMMA, seed=seed, **plan_kwargs)
    seconds = time.perf_counter() - t0
    out = evaluate_paths([plan.path(i) for i in range(len(plan.returns))], plan.success, goal=task.goal)
    out.update(weights=w.tolist(), train_seconds=seconds, train_env_steps=_model_steps(plan_kwargs, n_eval))
    return out


def _model_steps(plan_kwargs: dict, n_starts: int) -> int:
    """Model steps one plan_paths call may take (starting guesses x population x iterations x T per start, an
    upper bound: episodes that succeed stop early)."""
    defaults = {k: v.default for k, v in inspect.signature(plan_paths).parameters.items()
                if v.default is not inspect.Parameter.empty}
    kw = {**defaults, **plan_kwargs}
    return int(len(kw["inits"]) * kw["population"] * kw["iterations"] * MAX_STEPS * n_starts)

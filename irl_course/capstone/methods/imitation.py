"""The imitation baselines of chapter 11: behaviour cloning (the floor every imitation method must beat) and a
probabilistic movement primitive (:mod:`~irl_course.robot.movement_primitives`), the classical
learning-from-demonstration answer, conditioned on the start and the hook."""

from __future__ import annotations

import time

import numpy as np

from irl_course.capstone.demonstrations import expert_paths
from irl_course.capstone.protocol import (
    N_EVAL,
    evaluate_paths,
    evaluation_starts,
    human_reference,
    measure_policy,
    rollout_policy,
)
from irl_course.robot.envs.meat_hook_env import TCPMeatHookEnv, demonstrations_to_trajectories
from irl_course.robot.envs.meat_hook_task import MeatHookTask
from irl_course.robot.movement_primitives import COV_REG, N_BASIS, RIDGE, ProMPPolicy, fit_promp


def run_bc(viapoints=2, seed: int = 0, *, epochs: int = 200, hidden=(64, 64), n_eval: int = N_EVAL) -> dict:
    """Behaviour cloning on the demonstrations' (observation, action) pairs (:mod:`~irl_course.irl.bc`)."""
    from irl_course.irl.bc import behaviour_cloning

    expert = demonstrations_to_trajectories(expert_paths(), viapoints)
    t0 = time.perf_counter()
    res = behaviour_cloning(expert, TCPMeatHookEnv(viapoints=viapoints), epochs=epochs, seed=seed, hidden=hidden)
    seconds = time.perf_counter() - t0
    out = measure_policy(res.policy, evaluation_starts(seed, n_eval, viapoints), viapoints)
    out.update(train_seconds=seconds, train_env_steps=0)
    return out


def run_promp(viapoints=2, seed: int = 0, *, n_eval: int = N_EVAL, **fit_kwargs) -> dict:
    """The ProMP baseline (:mod:`~irl_course.robot.movement_primitives`), conditioned on start and hook;
    ``fit_kwargs`` go to ``fit_promp`` (``n_basis``, ``ridge``, ``cov_reg``)."""
    t0 = time.perf_counter()
    promp = fit_promp(expert_paths(), **fit_kwargs)
    seconds = time.perf_counter() - t0
    env_goal = MeatHookTask(viapoints).goal
    policy = ProMPPolicy(promp, env_goal)
    paths, success = rollout_policy(policy, evaluation_starts(seed, n_eval, viapoints), viapoints)
    out = evaluate_paths(paths, success)
    out.update(train_seconds=seconds, train_env_steps=0)
    return out



def evaluate_promp(seed: int = 0, n_eval: int = 20, viapoints=2, *, n_basis: int = N_BASIS, ridge: float = RIDGE,
                   cov_reg: float = COV_REG) -> dict:
    """Fit a ProMP to the 10 shipped demonstrations and measure it the way chapter 11 measures every method
    (:func:`run_promp`): ``n_eval`` unseen starts drawn by the env's own sampler,
    ``env.reset(seed=10_000 + 1000 seed + i)``, then success, Fréchet / DTW to the nearest demonstration,
    final distance, path length, jerk (per step) and steps; plus the demonstrations' own spread
    (:func:`~irl_course.capstone.protocol.human_reference`: ``human_spread_frechet``, ``human_nearest_frechet``,
    ``human_spread_dtw``, ``human_jerk``).

    The fit has no randomness: ``seed`` only picks the starts. ``viapoints`` (2, 4, 100) sets the env's
    observation and reward; the ProMP itself is conditioned on the start and the hook only. An episode ends at
    the success step, so ``final_distance`` is where the env declared success, not where the path would stop."""
    out = run_promp(viapoints, seed, n_eval=n_eval, n_basis=n_basis, ridge=ridge, cov_reg=cov_reg)
    out.update(human_reference(), method="promp", seed=int(seed), n_eval=int(n_eval),
               n_basis=int(n_basis), cov_reg=float(cov_reg),
               viapoints=viapoints if np.isscalar(viapoints) else "custom")
    return out

"""Train the curves that notebooks/07_imitation_and_gail.ipynb plots at full budget: ``irl_course/data/gail_curves.npz``.

* CartPole-v1: BC (30 epochs) and GAIL (FixedHorizon(500), 200k env steps, gail()'s defaults) from the first
  1, 4, 10 and 25 expert trajectories, for each seed: the greedy return over 20 fresh episodes of plain
  CartPole-v1 after training (``cartpole_bc``, ``cartpole_gail``: shape (seeds, counts)).
* Pendulum-v1, 10 expert trajectories, seed 0: GAIL with continuous actions (``HYPERPARAMETERS["Pendulum-v1"]``)
  and the discretised GAIL of thesis §8.3 (a discrete PPO on ``DiscreteActions(Pendulum-v1, BINS)``,
  the expert's torques rounded to the nearest level), 300k env steps each: greedy evaluation curves
  (``pendulum_steps``, ``pendulum_continuous``, ``pendulum_discrete``, 5 episodes per point).
* Pendulum-v1, BC (40 epochs) and GAIL (300k env steps) from 1, 4, 10 and 25 expert trajectories, for each seed:
  the greedy return over 20 fresh episodes (``pendulum_count_bc``, ``pendulum_count_gail``: (seeds, counts)).

All evaluations start from reset seeds 60_000 + seed + i, never the experts' (10_000 + i).

    .venv/bin/python -m benchmarks.make_gail_curves          # ~20 min on 2 shared cores
    .venv/bin/python -m benchmarks.make_gail_curves --seeds 0  # one seed only
    .venv/bin/python -m benchmarks.make_gail_curves --only pendulum-counts   # redo that part, keep the rest
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from irl_course.irl.bc import behaviour_cloning, first_episodes
from irl_course.irl.experts import load_expert
from irl_course.irl.gail import HYPERPARAMETERS, gail
from irl_course.irl.wrappers import DiscreteActions, discrete_actions, discretize_actions, fixed_horizon
from irl_course.utils.atomic import savez_atomic
from irl_course.utils.envs import evaluate_policy

DATA = Path(__file__).resolve().parent.parent / "irl_course" / "data"
COUNTS = (1, 4, 10, 25)
CARTPOLE_STEPS, PENDULUM_STEPS, BINS = 200_000, 300_000, 9


def cartpole(seeds) -> dict[str, np.ndarray]:
    expert = load_expert("cartpole")
    bc = np.zeros((len(seeds), len(COUNTS)))
    gl = np.zeros((len(seeds), len(COUNTS)))
    for i, seed in enumerate(seeds):
        for j, n in enumerate(COUNTS):
            demos = first_episodes(expert, n)
            start = time.perf_counter()
            clone = behaviour_cloning(demos, "CartPole-v1", epochs=30, seed=seed, progress=False)
            bc[i, j] = evaluate_policy(clone.policy, "CartPole-v1", 20, 60_000 + seed)[0]
            result = gail(fixed_horizon("CartPole-v1", 500), demos, total_steps=CARTPOLE_STEPS, seed=seed,
                          progress=False, **HYPERPARAMETERS["CartPole-v1"])
            gl[i, j] = evaluate_policy(result.policy, "CartPole-v1", 20, 60_000 + seed)[0]
            print(f"CartPole seed {seed}, {n:2d} trajectories: BC {bc[i, j]:6.1f}, GAIL {gl[i, j]:6.1f} "
                  f"({time.perf_counter() - start:.0f} s)", flush=True)
    return {"counts": np.array(COUNTS), "seeds": np.array(seeds), "cartpole_bc": bc, "cartpole_gail": gl,
            "cartpole_expert_return": np.array(expert.rewards.sum() / expert.n_episodes)}


def pendulum(seed: int = 0) -> dict[str, np.ndarray]:
    expert = first_episodes(load_expert("pendulum"), 10)
    levels = DiscreteActions(gym.make("Pendulum-v1"), BINS).levels
    out = {}
    for name, env, demos in (("continuous", "Pendulum-v1", expert),
                             ("discrete", discrete_actions("Pendulum-v1", BINS), discretize_actions(expert, levels))):
        start = time.perf_counter()
        result = gail(env, demos, total_steps=PENDULUM_STEPS, seed=seed, eval_env=env, eval_every=12_288,
                      eval_episodes=5, progress=False, **HYPERPARAMETERS["Pendulum-v1"])
        out["pendulum_steps"] = result.history["eval_steps"]
        out[f"pendulum_{name}"] = result.history["eval_mean"]
        print(f"Pendulum {name}: final greedy return {result.history['eval_mean'][-1]:.1f} "
              f"({time.perf_counter() - start:.0f} s)", flush=True)
    out["pendulum_expert_return"] = np.array(load_expert("pendulum").rewards.sum() / 25)
    out["pendulum_random_return"] = np.array(evaluate_policy(None, "Pendulum-v1", 20, 5_000)[0])
    out["pendulum_bins"] = np.array(BINS)
    return out


def _pendulum_count(seed: int, n: int) -> tuple[float, float]:
    torch.set_num_threads(1)
    demos = first_episodes(load_expert("pendulum"), n)
    clone = behaviour_cloning(demos, "Pendulum-v1", epochs=40, seed=seed, progress=False)
    bc = evaluate_policy(clone.policy, "Pendulum-v1", 20, 60_000 + seed)[0]
    result = gail("Pendulum-v1", demos, total_steps=PENDULUM_STEPS, seed=seed, progress=False,
                  **HYPERPARAMETERS["Pendulum-v1"])
    return float(bc), float(evaluate_policy(result.policy, "Pendulum-v1", 20, 60_000 + seed)[0])


def pendulum_counts(seeds, jobs: int = 2) -> dict[str, np.ndarray]:
    bc, gl = np.zeros((len(seeds), len(COUNTS))), np.zeros((len(seeds), len(COUNTS)))
    with ProcessPoolExecutor(max_workers=jobs) as pool:   # one (seed, count) pair per task
        futures = {pool.submit(_pendulum_count, seed, n): (i, j) for i, seed in enumerate(seeds)
                   for j, n in enumerate(COUNTS)}
        for future, (i, j) in futures.items():
            bc[i, j], gl[i, j] = future.result()
            print(f"Pendulum seed {seeds[i]}, {COUNTS[j]:2d} trajectories: BC {bc[i, j]:7.1f}, GAIL {gl[i, j]:7.1f}",
                  flush=True)
    return {"pendulum_count_bc": bc, "pendulum_count_gail": gl, "pendulum_count_seeds": np.array(seeds)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--only", choices=["pendulum-counts"], default=None)
    args = parser.parse_args()
    torch.set_num_threads(1)
    path = DATA / "gail_curves.npz"
    if args.only == "pendulum-counts":
        data = {**dict(np.load(path)), **pendulum_counts(args.seeds)}
    else:
        data = {**cartpole(args.seeds), **pendulum(), **pendulum_counts(args.seeds)}
    savez_atomic(path, **data)
    print(f"wrote {path} ({path.stat().st_size} bytes)")


if __name__ == "__main__":
    main()

"""Regenerate the DQN learning curves that notebooks/03_deep_q_learning.ipynb plots.

    .venv/bin/python -m benchmarks.make_dqn_ablation cartpole [--seeds 0 1 2] [--steps 50000]
    .venv/bin/python -m benchmarks.make_dqn_ablation mountaincar [--seeds 0] [--steps 120000]

``cartpole`` trains the seven configurations of the ablation (plain DQN, each improvement alone, all
of them together) with the RL-Zoo hyper-parameters of ``irl_course.deep.dqn.HYPERPARAMETERS`` and
writes ``irl_course/data/dqn_ablation_cartpole.npz``. ``mountaincar`` trains the Zoo configuration and
the thesis's (three hidden layers of 16 units, epsilon 1 -> 0 over 100k steps, thesis section 8.1.2)
and writes ``irl_course/data/dqn_mountaincar.npz``. Each file holds, per configuration and seed, the
mean 10-episode greedy return at every evaluation and the mean training-episode return in the same
step bins. Runs use one torch thread. The shipped CartPole file is the default run
``cartpole --seeds 0 1 2 --steps 50000`` (21 runs, about 30 minutes on 2 cores shared with other jobs);
``--only NAME ... --merge`` redoes some configurations.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np
import torch

from irl_course.deep.dqn import HYPERPARAMETERS, dqn
from irl_course.utils.atomic import savez_atomic

DATA = Path(__file__).resolve().parents[1] / "irl_course" / "data"

CARTPOLE_CONFIGS = {
    "plain": dict(),
    "+double": dict(double=True),
    "+dueling": dict(dueling=True),
    "+n-step (3)": dict(n_step=3),
    "+PER": dict(prioritized=True),
    "+noisy": dict(noisy=True),
    "all": dict(double=True, dueling=True, n_step=3, prioritized=True, noisy=True),
}

MOUNTAINCAR_CONFIGS = {
    "RL-Zoo (256, 256)": dict(HYPERPARAMETERS["MountainCar-v0"]),
    # Thesis section 8.1.2: 3 x 16 ReLU units, epsilon linearly 1 -> 0 over 100k steps, gamma 0.99;
    # the thesis gives no other values, so the rest are the Zoo's.
    "thesis (16, 16, 16)": dict(HYPERPARAMETERS["MountainCar-v0"], hidden=(16, 16, 16), gamma=0.99,
                                exploration_final_eps=0.0, exploration_fraction=100_000 / 120_000),
}


def binned_train_returns(result, edges: np.ndarray) -> np.ndarray:
    """Mean return of the training episodes that ended in each (edges[i-1], edges[i]] bin (NaN if none)."""
    h = result.history
    out = np.full(len(edges), np.nan)
    lo = 0
    for i, hi in enumerate(edges):
        mask = (h.episode_steps > lo) & (h.episode_steps <= hi)
        if mask.any():
            out[i] = h.episode_returns[mask].mean()
        lo = hi
    return out


def _one(env_id: str, kwargs: dict, seed: int, steps: int, eval_every: int, edges: np.ndarray):
    torch.set_num_threads(1)
    start = time.perf_counter()
    result = dqn(env_id, total_steps=steps, seed=seed, eval_every=eval_every, eval_episodes=10, progress=False,
                 **kwargs)
    return result.history.eval_returns.mean(axis=1), binned_train_returns(result, edges), time.perf_counter() - start


def run(env_id: str, configs: dict, seeds: list[int], steps: int, eval_every: int, out: Path, jobs: int,
        merge: bool = False) -> None:
    base = HYPERPARAMETERS.get(env_id, {})
    edges = np.arange(eval_every, steps + 1, eval_every)
    names = list(configs)
    eval_mean = np.full((len(names), len(seeds), len(edges)), np.nan, dtype=np.float32)
    train_mean = np.full_like(eval_mean, np.nan)
    seconds = np.zeros((len(names), len(seeds)), dtype=np.float32)
    tasks = {(c, s): (env_id, {**base, **configs[name]}, seed, steps, eval_every, edges)
             for c, name in enumerate(names) for s, seed in enumerate(seeds)}
    with ProcessPoolExecutor(max_workers=jobs) as pool:   # one (configuration, seed) run per task
        futures = {pool.submit(_one, *args): key for key, args in tasks.items()}
        for future in as_completed(futures):
            c, s = futures[future]
            eval_mean[c, s], train_mean[c, s], seconds[c, s] = future.result()
            print(json.dumps({"env": env_id, "config": names[c], "seed": seeds[s],
                              "seconds": round(float(seconds[c, s]), 1), "final_eval": float(eval_mean[c, s, -1]),
                              "best_eval": float(np.nanmax(eval_mean[c, s]))}), flush=True)
    command = "python -m benchmarks.make_dqn_ablation " + " ".join(sys.argv[1:])
    if merge and out.exists():           # keep the other configurations of an earlier run with the same grid
        old = dict(np.load(out))
        if old["steps"].tolist() == edges.tolist() and old["seeds"].tolist() == list(seeds):
            keep = [n for n in old["configs"].tolist() if n not in names]
            idx = [old["configs"].tolist().index(n) for n in keep]
            order = [n for n in list(CARTPOLE_CONFIGS) + list(MOUNTAINCAR_CONFIGS) if n in keep + names]
            rows = {n: (old["eval_mean"][i], old["train_mean"][i], old["seconds"][i]) for n, i in zip(keep, idx)}
            rows.update({n: (eval_mean[c], train_mean[c], seconds[c]) for c, n in enumerate(names)})
            names = order
            command = f"{old['command']}; then {command}"
            eval_mean, train_mean, seconds = (np.stack([rows[n][k] for n in names]) for k in range(3))
        else:
            raise SystemExit(f"--merge: {out} has a different step grid or seeds; rerun every configuration")
    savez_atomic(out, configs=np.array(names), seeds=np.array(seeds), steps=edges, eval_mean=eval_mean,
                        train_mean=train_mean, seconds=seconds, env_id=np.array(env_id),
                        command=np.array(command))
    print(f"wrote {out} ({out.stat().st_size / 1024:.1f} KiB)", flush=True)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("task", choices=["cartpole", "mountaincar"])
    parser.add_argument("--seeds", type=int, nargs="+", default=None)
    parser.add_argument("--steps", type=int, default=None)
    parser.add_argument("--only", nargs="+", default=None, help="configuration names to run (default: all)")
    parser.add_argument("--eval-every", type=int, default=None)
    parser.add_argument("--jobs", type=int, default=1, help="runs in parallel processes")
    parser.add_argument("--merge", action="store_true", help="with --only: replace those configurations in the "
                        "existing file and keep the others")
    args = parser.parse_args(argv)
    if args.task == "cartpole":
        configs, env_id, steps, seeds, every = CARTPOLE_CONFIGS, "CartPole-v1", 50_000, [0, 1, 2], 2500
        out = DATA / "dqn_ablation_cartpole.npz"
    else:
        configs, env_id, steps, seeds, every = MOUNTAINCAR_CONFIGS, "MountainCar-v0", 120_000, [0], 5000
        out = DATA / "dqn_mountaincar.npz"
    if args.only:
        configs = {k: configs[k] for k in args.only}
    run(env_id, configs, args.seeds or seeds, args.steps or steps, args.eval_every or every, out, args.jobs,
        args.merge)


if __name__ == "__main__":
    main()

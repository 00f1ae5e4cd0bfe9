"""Train the untrained-discriminator control of notebooks/07_imitation_and_gail.ipynb at full budget:
``irl_course/data/gail_control.npz``.

Three gail() runs on CartPole-v1 with the chapter's settings (the first 10 expert trajectories, seed 1,
gail()'s defaults, 150k env steps, a greedy evaluation of 5 episodes on plain CartPole-v1 every 10,240 env
steps from gail()'s own evaluation seeds): GAIL on ``fixed_horizon("CartPole-v1", 500)``, the same with a
frozen, untrained D, and a frozen, untrained D on plain CartPole-v1. Per run (prefixes ``gail_fixed_``,
``untrained_fixed_``, ``untrained_variable_``): ``eval_steps``, ``eval_returns``, ``steps`` (per iteration),
``d_acc_expert``, ``d_acc_policy`` and ``cpu_seconds`` (training only). The notebook plots these and keeps
a shorter live run of its own. Arrays only (no pickles), a few kB.

    .venv/bin/python -m benchmarks.make_gail_control   # the three runs side by side: 70-80 CPU s of training each
"""

from __future__ import annotations

import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import torch

from irl_course.irl.bc import first_episodes
from irl_course.irl.experts import load_expert
from irl_course.irl.gail import gail
from irl_course.irl.wrappers import fixed_horizon
from irl_course.utils.atomic import savez_atomic

DATA = Path(__file__).resolve().parent.parent / "irl_course" / "data"
STEPS, EVERY, SEED, TRAJECTORIES = 150_000, 10_240, 1, 10
RUNS = {   # name: (fixed horizon?, train D?)
    "gail_fixed": (True, True),
    "untrained_fixed": (True, False),
    "untrained_variable": (False, False),
}
# file key -> history key (the file's eval_returns are the mean of each evaluation's 5 episodes)
KEYS = {"eval_steps": "eval_steps", "eval_returns": "eval_mean", "steps": "steps", "d_acc_expert": "d_acc_expert",
        "d_acc_policy": "d_acc_policy"}


def run(name: str) -> dict[str, np.ndarray]:
    torch.set_num_threads(1)
    fixed, train = RUNS[name]
    env = fixed_horizon("CartPole-v1", 500) if fixed else "CartPole-v1"
    start = time.perf_counter()
    result = gail(env, first_episodes(load_expert("cartpole"), TRAJECTORIES), total_steps=STEPS, seed=SEED,
                  train_discriminator=train, eval_env="CartPole-v1", eval_every=EVERY, eval_episodes=5,
                  progress=False)
    print(f"{name}: final greedy return {result.history['eval_mean'][-1]:.1f} ({result.cpu_seconds:.0f} CPU s, "
          f"{time.perf_counter() - start:.0f} s wall)", flush=True)
    out = {f"{name}_{k}": np.asarray(result.history[key], dtype=float) for k, key in KEYS.items()}
    out[f"{name}_cpu_seconds"] = np.array(result.cpu_seconds)
    return out


def main() -> None:
    with ProcessPoolExecutor(max_workers=len(RUNS)) as pool:
        parts = list(pool.map(run, RUNS))
    data = {k: v for part in parts for k, v in part.items()}
    data |= {"total_steps": np.array(STEPS), "eval_every": np.array(EVERY), "seed": np.array(SEED),
             "trajectories": np.array(TRAJECTORIES)}
    path = DATA / "gail_control.npz"
    savez_atomic(path, **data)
    print(f"wrote {path} ({path.stat().st_size} bytes)")


if __name__ == "__main__":
    main()

"""Train the learning curves that notebooks/04_policy_gradients.ipynb plots at full budget.

Writes small .npz files under irl_course/data/ (a few kB each): for every setting and seed the
deterministic evaluation curve (``<name>_steps``, ``<name>_returns``, 5 episodes per point).

    python -m benchmarks.make_pg_curves            # everything: ~25 min on 2 shared cores
    python -m benchmarks.make_pg_curves ppo_no_norm   # retrain one setting, merged into its file

Files: pg_cartpole.npz (VPG, TRPO, PPO on CartPole-v1) and pg_pendulum.npz (PPO with and without
the continuous-control tricks, TRPO and VPG with them, on Pendulum-v1).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import torch

from benchmarks.bench_pg import PENDULUM_PPO
from irl_course.deep.ppo import ppo
from irl_course.deep.trpo import trpo
from irl_course.deep.vpg import vpg
from irl_course.utils.atomic import savez_atomic

DATA = Path(__file__).resolve().parent.parent / "irl_course" / "data"
SEEDS = (0, 1, 2)
NORMALISE = dict(normalize_obs=True, normalize_reward=True)
CARTPOLE = {  # name: (function, kwargs); 100k env steps each
    "vpg": (vpg, {}),
    "trpo": (trpo, {}),
    "ppo": (ppo, {}),
}
PENDULUM = {  # 150k env steps each
    "ppo_obs_and_reward_norm": (ppo, PENDULUM_PPO),
    "ppo_obs_norm_only": (ppo, {**PENDULUM_PPO, "normalize_reward": False}),
    "ppo_no_norm": (ppo, {**PENDULUM_PPO, "normalize_obs": False, "normalize_reward": False}),
    "ppo_gamma_0.99_obs_and_reward_norm": (ppo, {**PENDULUM_PPO, "gamma": 0.99}),
    "ppo_gamma_0.99_no_norm": (ppo, {**PENDULUM_PPO, "gamma": 0.99, "normalize_obs": False,
                                     "normalize_reward": False}),
    "trpo_obs_and_reward_norm": (trpo, dict(n_envs=4, n_steps=1024, gamma=0.9, gae_lambda=0.95, **NORMALISE)),
    "vpg_obs_and_reward_norm": (vpg, dict(n_envs=4, n_steps=1024, gamma=0.9, gae_lambda=0.95, **NORMALISE)),
}


def curves(env_id: str, settings: dict, total_steps: int, eval_every: int, seeds=SEEDS) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for name, (fn, kwargs) in settings.items():
        steps, returns = [], []
        for seed in seeds:
            start = time.perf_counter()
            result = fn(env_id, total_steps=total_steps, seed=seed, eval_every=eval_every, eval_episodes=5,
                        progress=False, **kwargs)
            steps.append(result.history["eval_steps"])
            returns.append(result.history["eval_mean"])
            print(f"{env_id} {name} seed {seed}: best {returns[-1].max():.1f}, last {returns[-1][-1]:.1f} "
                  f"({time.perf_counter() - start:.0f} s)", flush=True)
        out[f"{name}_steps"] = np.asarray(steps[0], dtype=np.int64)
        out[f"{name}_returns"] = np.asarray(returns, dtype=np.float32)  # (seeds, points)
    out["seeds"] = np.asarray(seeds)
    return out


def main(names: list[str]) -> None:
    """No names: train everything. Names: (re)train only those settings and merge them into the files."""
    torch.set_num_threads(1)
    unknown = set(names) - set(CARTPOLE) - set(PENDULUM)
    if unknown:
        raise SystemExit(f"unknown settings {sorted(unknown)}; available: {sorted(CARTPOLE) + sorted(PENDULUM)}")
    jobs = [("pg_cartpole.npz", "CartPole-v1", CARTPOLE, 100_000, 4096, SEEDS),
            ("pg_pendulum.npz", "Pendulum-v1", PENDULUM, 150_000, 8192, (0, 1))]
    for filename, env_id, settings, total_steps, eval_every, seeds in jobs:
        chosen = {k: v for k, v in settings.items() if not names or k in names}
        if not chosen:
            continue
        path = DATA / filename
        data = dict(np.load(path)) if names and path.exists() else {}
        data.update(curves(env_id, chosen, total_steps, eval_every, seeds))
        savez_atomic(path, **data)


if __name__ == "__main__":
    import sys

    main(sys.argv[1:])

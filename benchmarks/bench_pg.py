"""Sample efficiency and speed of chapter 04's VPG, TRPO and PPO (JSON lines, 3 seeds per setting).

For each (algorithm, env) setting and seed: the first env step at which a 10-episode deterministic
evaluation reaches the threshold (CartPole-v1: 475, Pendulum-v1: -200; ``null`` if never), the final
policy's 20-episode mean and std, training wall-clock (evaluations excluded) and env steps/s; and the
final and best policies (``result.policy``, ``result.best_policy``) on 20 held-out episodes (reset seeds
1_000_000 + i, which the training evaluations that chose the best never used: ``irl_course.evaluate_policy``).

    python -m benchmarks pg                              # every setting
    python -m benchmarks.bench_pg ppo CartPole-v1        # one setting
    python -m benchmarks.bench_pg trpo CartPole-v1 --seeds 0 1

The reference figures are the ones quoted in the chapter's issue for SB3 / sb3-contrib with the same
settings; they were not measured by this script (no peer library is installed).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from benchmarks._common import emit
from irl_course import evaluate_policy
from irl_course.deep.ppo import ppo
from irl_course.deep.trpo import trpo
from irl_course.deep.vpg import vpg

ALGORITHMS = {"vpg": vpg, "trpo": trpo, "ppo": ppo}
THRESHOLD = {"CartPole-v1": 475.0, "Pendulum-v1": -200.0}
PENDULUM_PPO = dict(n_envs=4, n_steps=1024, batch_size=256, n_epochs=10, gamma=0.9, gae_lambda=0.95, lr=1e-3,
                    lr_anneal=False, clip=0.2, clip_anneal=False, ent_coef=0.0, normalize_obs=True,
                    normalize_reward=True)
SETTINGS = {  # (algorithm, env): (total_steps, eval_every, kwargs, reference quoted in the issue)
    ("ppo", "CartPole-v1"): (25_000, 1024, {}, "SB3 PPO (RL-Zoo): solved ~20k steps, ~3,200 env steps/s"),
    ("trpo", "CartPole-v1"): (15_360, 1024, {}, "sb3-contrib TRPO: solved ~10k steps, ~2,500 env steps/s"),
    ("ppo", "Pendulum-v1"): (150_000, 8192, PENDULUM_PPO, "RL-Zoo PPO (with gSDE): >= -200 within ~1e5 steps"),
    ("vpg", "CartPole-v1"): (200_000, 10_240, {}, "target: >= 450 within 200k steps"),
}


def run(algorithm: str, env_id: str, seed: int) -> dict:
    total_steps, eval_every, kwargs, reference = SETTINGS[(algorithm, env_id)]
    start = time.perf_counter()
    result = ALGORITHMS[algorithm](env_id, total_steps=total_steps, seed=seed, eval_every=eval_every,
                                   eval_episodes=10, progress=False, **kwargs)
    wall = time.perf_counter() - start
    h = result.history
    reached = np.flatnonzero(h["eval_mean"] >= THRESHOLD[env_id])
    final = evaluate_policy(result.policy, env_id, 20, 50_000 + seed, return_episode_returns=True)
    heldout = {k: None if p is None else round(float(evaluate_policy(p, env_id, 20)[0]), 1)
               for k, p in (("final_heldout", result.policy), ("best_heldout", result.best_policy))}
    return {"benchmark": "pg", "algorithm": algorithm, "env": env_id, "seed": seed, "total_steps": result.env_steps,
            "threshold": THRESHOLD[env_id],
            "first_step_at_threshold": int(h["eval_steps"][reached[0]]) if reached.size else None,
            "best_eval": round(float(h["eval_mean"].max()), 1),
            "final_mean": round(float(final.mean()), 1), "final_std": round(float(final.std()), 1),
            **heldout, "best_eval_step": h["best_eval_step"],
            "train_seconds": round(result.train_seconds, 2), "wall_seconds_with_evals": round(wall, 2),
            "env_steps_per_s": round(result.env_steps / result.train_seconds), "reference": reference,
            "torch_threads": torch.get_num_threads()}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("algorithm", nargs="?", choices=sorted(ALGORITHMS))
    parser.add_argument("env", nargs="?", choices=sorted(THRESHOLD))
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    args = parser.parse_args(argv or [])
    torch.set_num_threads(1)  # 64-unit networks: threads only add overhead
    chosen = [k for k in SETTINGS if (args.algorithm in (None, k[0])) and (args.env in (None, k[1]))]
    if not chosen:
        raise SystemExit(f"no setting for {args.algorithm} on {args.env}; available: {list(SETTINGS)}")
    for algorithm, env_id in chosen:
        records = [run(algorithm, env_id, seed) for seed in args.seeds]
        for record in records:
            emit(record)
        firsts = [r["first_step_at_threshold"] for r in records]
        emit({"benchmark": "pg", "algorithm": algorithm, "env": env_id, "summary": True,
              "seeds_reaching_threshold": sum(f is not None for f in firsts), "of": len(records),
              "first_steps": firsts,
              "median_env_steps_per_s": round(float(np.median([r["env_steps_per_s"] for r in records])))})


if __name__ == "__main__":
    import sys

    main(sys.argv[1:])

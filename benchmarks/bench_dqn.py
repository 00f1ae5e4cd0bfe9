"""DQN benchmark: steps to solve CartPole-v1 / MountainCar-v0, final greedy return, speed, memory.

    .venv/bin/python -m benchmarks dqn                                   # everything (~15 min of CPU)
    .venv/bin/python -m benchmarks.bench_dqn CartPole-v1 --seeds 0 1 2   # a part
    .venv/bin/python -m benchmarks.bench_dqn buffer micro                # the 1M buffer; per-call costs

For each environment and seed: train ``dqn`` with the RL-Zoo hyper-parameters of
``irl_course.deep.dqn.HYPERPARAMETERS`` (plain DQN, hard target updates), run a 10-episode greedy
evaluation every ``EVAL_EVERY`` steps and report the first step at which its mean reached the solved
threshold, then a final 20-episode greedy evaluation of the last policy, the same of the best one (on the
held-out seeds of ``irl_course.evaluate_policy``), the training wall-clock (evaluations excluded),
environment steps per second and the process's peak resident memory. Torch runs on one thread.
"""

from __future__ import annotations

import argparse
import resource
import sys
import time

import numpy as np
import torch

from benchmarks._common import emit
from irl_course.deep.buffers import ReplayBuffer
from irl_course.deep.dqn import HYPERPARAMETERS, dqn
from irl_course.utils.envs import evaluate_policy

SOLVED = {"CartPole-v1": 475.0, "MountainCar-v0": -110.0}
STEPS = {"CartPole-v1": 50_000, "MountainCar-v0": 120_000}
EVAL_EVERY = {"CartPole-v1": 1000, "MountainCar-v0": 2000}


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # Linux reports KiB


def current_rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * resource.getpagesize() / 2**20


def bench_env(env_id: str, seed: int) -> None:
    start = time.perf_counter()
    result = dqn(env_id, total_steps=STEPS[env_id], seed=seed, eval_every=EVAL_EVERY[env_id], eval_episodes=10,
                 progress=False, **HYPERPARAMETERS[env_id])
    wall = time.perf_counter() - start
    final = evaluate_policy(result.policy, env_id, 20, 100_000 + seed, return_episode_returns=True)
    emit({"benchmark": "dqn_solve", "env": env_id, "seed": seed, "total_steps": STEPS[env_id],
          "threshold": SOLVED[env_id], "first_solved_step": result.first_solved_step(SOLVED[env_id]),
          "best_eval_mean": float(result.history.eval_returns.mean(axis=1).max()),
          "final_eval_mean": float(final.mean()), "final_eval_std": float(final.std()),
          "best_eval_step": result.history.best_eval_step,
          "best_heldout_mean": (None if result.best_policy is None       # no evaluation ran: no best policy
                                else float(evaluate_policy(result.best_policy, env_id, 20)[0])),
          "wall_seconds": round(wall, 1), "train_seconds": round(result.train_seconds, 1),
          "env_steps_per_second": round(result.steps_per_second, 1),
          "gradient_steps_per_env_step": HYPERPARAMETERS[env_id]["gradient_steps"]
          / HYPERPARAMETERS[env_id]["train_freq"],
          "peak_rss_mb": round(peak_rss_mb(), 1), "torch_threads": torch.get_num_threads()})


def bench_buffer(capacity: int = 1_000_000) -> None:
    before = current_rss_mb()
    buf = ReplayBuffer(capacity, obs_shape=(4,))
    chunk = 100_000
    obs = np.random.default_rng(0).standard_normal((chunk, 4)).astype(np.float32)
    for _ in range(capacity // chunk):     # touch every page
        buf.add_batch(obs, np.zeros(chunk, dtype=np.int64), np.ones(chunk), obs, np.zeros(chunk, dtype=bool))
    emit({"benchmark": "dqn_buffer", "capacity": capacity, "obs_shape": [4], "array_mb": round(buf.nbytes / 2**20, 1),
          "rss_increase_mb": round(current_rss_mb() - before, 1)})


def bench_micro() -> None:
    """The per-call costs behind the speed choices in dqn.py (256x256 CartPole network, batch 64)."""
    from benchmarks._common import time_per_call
    from irl_course.deep.dqn import GreedyPolicy
    from irl_course.deep.q_networks import QNetwork

    q = QNetwork(4, 2, (256, 256))
    obs = np.zeros(4, dtype=np.float32)
    policy = GreedyPolicy(q, 4, torch.device("cpu"))

    def act_naive():
        return int(q(torch.tensor(obs).unsqueeze(0)).argmax())     # new tensor, autograd on

    x, y = torch.randn(64, 4), torch.randn(64, 2)
    record = {"benchmark": "dqn_micro",
              "act_preallocated_no_grad_us": round(time_per_call(lambda: policy(obs)) * 1e6, 1),
              "act_new_tensor_with_grad_us": round(time_per_call(act_naive) * 1e6, 1)}
    for kind in ("fused", "foreach"):
        opt = torch.optim.Adam(q.parameters(), lr=1e-3, **{kind: True})
        torch.nn.functional.mse_loss(q(x), y).backward()
        record[f"adam_{kind}_step_us"] = round(time_per_call(opt.step) * 1e6, 1)
    emit(record)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="DQN benchmark")
    parser.add_argument("what", nargs="*", default=["micro", "buffer", "CartPole-v1", "MountainCar-v0"],
                        help="'buffer', 'micro' and/or environment ids")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    args = parser.parse_args([] if argv is None else argv)
    torch.set_num_threads(1)
    for what in args.what:
        if what == "buffer":
            bench_buffer()
        elif what == "micro":
            bench_micro()
        elif what in SOLVED:
            for seed in args.seeds:
                bench_env(what, seed)
        else:
            raise SystemExit(f"unknown target {what!r}: use 'buffer', 'micro', {', '.join(SOLVED)}")


if __name__ == "__main__":
    main(sys.argv[1:])

"""GAIL on CartPole-v1 with a fixed 500-step horizon, and the untrained-discriminator control.

For each seed (argv, default 0 1 2) and each case, one JSON line: env steps until the running true
return (mean over the episodes of one iteration) first reaches 0.9 x the expert's return (null if never),
the final deterministic evaluation return, wall-clock seconds. ``case``:

* ``gail_fixed_horizon``: GAIL, FixedHorizon(500) (the honest test of the learned reward);
* ``untrained_d_fixed_horizon``: the same with a frozen, untrained discriminator (should not learn);
* ``untrained_d_variable_length``: frozen untrained D on plain CartPole-v1: the survival bonus alone.

Run: ``.venv/bin/python -m benchmarks gail`` or ``.venv/bin/python benchmarks/bench_gail.py 0 1 2``;
``GAIL_STEPS`` sets the budget (default 200000).
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np
import torch

try:
    from benchmarks._common import emit
except ImportError:  # run as a script
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    from benchmarks._common import emit

from irl_course.irl.bc import first_episodes
from irl_course.irl.experts import load_expert
from irl_course.irl.gail import gail
from irl_course.irl.wrappers import fixed_horizon
from irl_course.utils.envs import evaluate

CASES = {"gail_fixed_horizon": (True, True), "untrained_d_fixed_horizon": (True, False),
         "untrained_d_variable_length": (False, False)}


def run(seed: int, case: str, steps: int) -> dict:
    fixed, train = CASES[case]
    expert = first_episodes(load_expert("cartpole"), 10)
    expert_return = float(expert.rewards.sum() / expert.n_episodes)
    env = fixed_horizon("CartPole-v1", 500) if fixed else "CartPole-v1"
    start = time.perf_counter()
    result = gail(env, expert, total_steps=steps, seed=seed, train_discriminator=train, progress=False)
    seconds = time.perf_counter() - start
    h = result.history
    hit = np.flatnonzero(np.nan_to_num(h["true_return"], nan=-np.inf) >= 0.9 * expert_return)
    final = float(evaluate("CartPole-v1", result.policy, episodes=10, seed=10_000 + seed).mean())
    return {"bench": "gail_cartpole", "case": case, "seed": seed, "total_steps": steps, "expert_return": expert_return,
            "steps_to_90pct": int(h["steps"][hit[0]]) if hit.size else None, "final_eval_return": final,
            "seconds": round(seconds, 1)}


def main(argv: list[str] | None = None) -> None:
    torch.set_num_threads(1)
    argv = sys.argv[1:] if argv is None else argv
    seeds = [int(s) for s in argv if s.isdigit()] or [0, 1, 2]
    steps = int(os.environ.get("GAIL_STEPS", "200000"))
    for case in CASES:
        for seed in seeds:
            emit(run(seed, case, steps))


if __name__ == "__main__":
    main()

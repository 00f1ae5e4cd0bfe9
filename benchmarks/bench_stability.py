"""Chapter 10: the thesis's stability test (§7.2.2, Figures 7.5-7.8) with a learning DQN.

    python -m benchmarks stability                                              # 100k steps, PyBullet and TCP sim
    python -m benchmarks.bench_stability --steps 100000 --save                  # also write the curves for notebook 10

A DQN (``irl_course.robot.envs.monitor.STABILITY_DQN``) learns the discrete reach task from the thesis's start to
its goal, at most 100 steps per episode, while every episode's mean time per step is recorded: inside
``env.step`` (the simulator) and from step to step (simulator + agent, the thesis's measure). One JSON line per
environment: episodes, collisions and crashed episodes (in the first and second half of the run), the mean return
of the first and last tenth of the episodes, and for the time per step the mean of the first and last 10% of the
episodes after epsilon reached its final value (``greedy_from``), their ratio (target: within +-20%, i.e.
0.8-1.2) and the slope of a linear trend. The load average is printed too: wall-clock ratios on a shared CPU
move with what else runs.
``--save`` writes ``irl_course/data/stability_dqn.npz``.
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import time
from pathlib import Path

import numpy as np

from benchmarks._common import emit
from irl_course.robot.envs.monitor import drift, stability_test
from irl_course.utils.atomic import savez_atomic

OUT = Path(__file__).resolve().parents[1] / "irl_course" / "data" / "stability_dqn.npz"
ENVS = {"pybullet": "irl_course/UR5Reach-v0", "tcp": "irl_course/TCPReach-v0"}


def run(steps: int, seed: int, save: bool) -> None:
    arrays = {}
    for name, env_id in ENVS.items():
        start = time.perf_counter()
        rec = stability_test(env_id, total_steps=steps, seed=seed, progress=False)
        wall = time.perf_counter() - start
        k, n = int(rec["greedy_from"]), len(rec["steps"])
        tenth = max(1, n // 10)
        row = {"bench": "stability", "env": env_id, "seed": seed, "total_steps": steps, "episodes": n,
               "unfinished_episodes": int((~rec["finished"]).sum()), "collision_steps": int(rec["collisions"].sum()),
               "crashed_episodes": int(rec["crashed"].sum()),
               "crashed_first_half": int(rec["crashed"][: n // 2].sum()),
               "crashed_second_half": int(rec["crashed"][n // 2:].sum()),
               "return_first_tenth": round(float(rec["return"][:tenth].mean()), 2),
               "return_last_tenth": round(float(rec["return"][-tenth:].mean()), 2),
               "greedy_from_episode": k, "wall_seconds": round(wall, 1),
               "load_average_1min": round(os.getloadavg()[0], 2),
               "process_peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)}
        for which in ("env_ms", "loop_ms", "reset_ms"):   # per-step times weighted by steps; resets once each
            weights = rec["steps"][k:] if which != "reset_ms" else np.ones(n - k)
            d = drift(rec[which][k:], weights)
            row[which] = {key: round(v, 4) for key, v in d.items()}
        row["within_20_percent"] = {w: bool(0.8 <= row[w]["ratio"] <= 1.2) for w in ("env_ms", "loop_ms")}
        emit(row)
        for key, v in rec.items():
            arrays[f"{name}_{key}"] = v
    if save:
        savez_atomic(OUT, total_steps=steps, seed=seed, **arrays)
        print(f"wrote {OUT}", file=sys.stderr)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--save", action="store_true")
    args = parser.parse_args([] if argv is None else argv)
    run(args.steps, args.seed, args.save)


if __name__ == "__main__":
    main(sys.argv[1:])

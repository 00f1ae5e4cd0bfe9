"""Why does DQN's *final* policy collapse on CartPole-v1? One change to the defaults at a time.

    nice -n 10 env OMP_NUM_THREADS=1 .venv/bin/python -m benchmarks.dqn_final_policy              # all variants
    nice -n 10 env OMP_NUM_THREADS=1 .venv/bin/python -m benchmarks.dqn_final_policy default mse  # some of them
    .venv/bin/python -m benchmarks.dqn_final_policy --table                                        # table only

Each variant trains ``dqn`` at the course's defaults (the RL-Zoo CartPole values, 50k env steps) with one
setting changed, for each seed, and evaluates the *returned* policy (the last network) on 10 fresh episodes
whose start states no training evaluation used (seeds 1_000_000 + i). A run counts as solved when that mean is
>= 475. The best policy kept by the periodic evaluation (every 2,500 steps, 10 episodes) is judged on the same
held-out episodes where the trainer has one (``result.best_policy``).

Runs are appended as JSON lines to ``outputs/dqn_final_policy.jsonl`` and skipped when already there, so the
script can be stopped and resumed; the table is printed from that file.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

STEPS = 50_000
SOLVED = 475.0
HELDOUT = 1_000_000   # first seed of the held-out evaluation episodes

# One change to dqn()'s defaults per variant.
VARIANTS = {
    "default": {},
    "lr_decay": {"learning_rate_final": 0.0},          # linear decay of Adam's step size to 0 at the last step
    "lr_decay_10pct": {"learning_rate_final": 2.3e-4},
    "eps_final_0.01": {"exploration_final_eps": 0.01},
    "eps_final_0.1": {"exploration_final_eps": 0.10},
    "target_1000": {"target_update_interval": 1000},   # hard copy every 4 bursts instead of every burst
    "polyak_0.005": {"target_update_interval": 1, "tau": 0.005},
    "mse": {"loss": "mse"},
    "clip_1": {"max_grad_norm": 1.0},
    "no_clip": {"max_grad_norm": None},
    "lr_1e-3": {"learning_rate": 1e-3},
}


def run_one(variant: str, seed: int) -> dict:
    import torch

    from irl_course.deep.dqn import dqn
    from irl_course.utils.envs import evaluate_policy

    torch.set_num_threads(1)
    t0 = time.perf_counter()
    result = dqn("CartPole-v1", total_steps=STEPS, seed=seed, eval_every=2_500, eval_episodes=10, progress=False,
                 device="cpu", **VARIANTS[variant])
    final = evaluate_policy(result.policy, "CartPole-v1", 10, HELDOUT, return_episode_returns=True)
    record = {"variant": variant, "seed": seed, "final_mean": float(final.mean()),
              "eval_max": float(result.history.eval_returns.mean(axis=1).max()),
              "first_solved": result.first_solved_step(SOLVED), "wall_s": round(time.perf_counter() - t0, 1)}
    if getattr(result, "best_policy", None) is not None:
        record["best_heldout_mean"] = float(evaluate_policy(result.best_policy, "CartPole-v1", 10, HELDOUT)[0])
    return record


def table(path: Path) -> None:
    rows: dict[str, list[dict]] = {}
    for line in path.read_text().splitlines():
        r = json.loads(line)
        rows.setdefault(r["variant"], []).append(r)
    print(f"{'variant':<16} {'seeds':>5} {'solved':>7} {'final mean per seed':<36} {'best(held-out)':<16} {'s/run':>6}")
    for name in [v for v in VARIANTS if v in rows]:
        rs = sorted(rows[name], key=lambda r: r["seed"])
        finals = [r["final_mean"] for r in rs]
        best = [r.get("best_heldout_mean") for r in rs]
        best_txt = (f"{sum(b >= SOLVED for b in best)}/{len(best)} solved" if all(b is not None for b in best)
                    else "-")
        print(f"{name:<16} {len(rs):>5} {sum(f >= SOLVED for f in finals):>3}/{len(rs):<3} "
              f"{' '.join(f'{f:5.0f}' for f in finals):<36} {best_txt:<16} {np.mean([r['wall_s'] for r in rs]):6.0f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("variants", nargs="*", default=list(VARIANTS), help=f"any of {list(VARIANTS)}")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument("--jobs", type=int, default=1, help="runs in parallel (one torch thread each)")
    parser.add_argument("--out", type=Path, default=Path(os.environ.get("IRL_COURSE_OUTPUTS", "outputs"))
                        / "dqn_final_policy.jsonl")
    parser.add_argument("--table", action="store_true", help="only print the table of the runs already done")
    args = parser.parse_args()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    if not args.table:
        done = set()
        if args.out.exists():
            done = {(r["variant"], r["seed"]) for r in map(json.loads, args.out.read_text().splitlines())}
        todo = [(v, s) for v in args.variants for s in args.seeds if (v, s) not in done]
        with ProcessPoolExecutor(max_workers=args.jobs) as pool:
            for record in pool.map(run_one, *zip(*todo)) if todo else []:
                print(json.dumps(record), flush=True)
                with args.out.open("a") as f:
                    f.write(json.dumps(record) + "\n")
    if args.out.exists():
        table(args.out)


if __name__ == "__main__":
    main()

"""Chapter 11's held-out tasks (:mod:`irl_course.capstone.held_out`): every method on every task, the same starts.

    python -m benchmarks.run_held_out                         # N = 2, 4; seeds 0-2; 20 starts; full planner
    python -m benchmarks.run_held_out --seeds 1 --n-eval 10 --population 32 --iterations 8   # quick look
    python -m benchmarks.run_held_out --table benchmarks/records/held_out_2026-12-25.jsonl  # the table only

Each cell (task x method x N x seed) is one JSON line in ``--out`` (default
``benchmarks/records/held_out_<date>.jsonl``); a rerun skips the cells already there. The table gives, per
task, method and N, the success rate (%) over the seeds: the mean, with its 95 % bootstrap interval from 3
seeds on (one or two seeds: the mean alone, marked), the seed count in brackets, and next to it the same
methods' success on the shipped task in the shipped grid, for the same seeds.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_METHODS = ("promp", "bc", "rl_planner", "lp_irl", "projection", "max_margin")


def cell_key(r: dict) -> tuple:
    return (r["task"], r["method"], int(r["viapoints"]), int(r["seed"]), r.get("solver", ""))


def _home_task() -> dict:
    """Success % of the shipped grid's trials on the task the demonstrations were recorded in, per (method,
    N, seed): the same methods and weights, measured on the protocol's starts at the shipped hook."""
    from irl_course.capstone.grid import load_results

    out = {}
    for t in load_results()["trials"]:
        if (t.get("mu_source", "demos") == "demos" and not t.get("network") and not t.get("variant")
                and not t.get("planner") and t.get("stage", "tcp") == "tcp"):
            out[(t["method"], int(t["viapoints"]), int(t["seed"]))] = 100 * t["success_rate"]
    return out


def _fmt(ci, n: int) -> str:
    m, lo, hi = ci
    return f"{m:.0f} [{lo:.0f}, {hi:.0f}] ({n})" if n >= 3 else f"{m:.0f} ({n} seed{'s' if n > 1 else ''}, no interval)"


def table(records) -> str:
    """Success % per task (rows: method, N) over seeds, with the 95 % interval where there are >= 3 seeds."""
    from irl_course.capstone.held_out import HELD_OUT_TASKS
    from irl_course.utils.stats import bootstrap_ci

    groups: dict[tuple, list] = {}
    for r in records:
        groups.setdefault((r["method"] + (" (PPO)" if r.get("solver") == "ppo" and r["method"] != "rl_ppo" else ""),
                           int(r["viapoints"]), r["task"]), []).append(r)
    tasks = [t for t in HELD_OUT_TASKS if any(k[2] == t for k in groups)]
    rows = sorted({k[:2] for k in groups}, key=lambda k: (k[1], k[0]))
    home = _home_task()
    lines = ["| method | N | shipped task (grid) | " + " | ".join(tasks) + " |", "|---|---|---|" + "---|" * len(tasks)]
    for method, n in rows:
        seeds = sorted({int(r["seed"]) for t in tasks for r in groups.get((method, n, t), [])})
        shipped = [home[(method, n, s)] for s in seeds if (method, n, s) in home]
        cells = [_fmt(bootstrap_ci(shipped, n_resamples=5000), len(shipped)) if shipped else "—"]
        for t in tasks:
            recs = groups.get((method, n, t))
            if not recs:
                cells.append("—")
                continue
            vals = [100 * r["success_rate"] for r in recs]
            blocked = np.mean([r["blocked_steps"] for r in recs])
            extra = f", blocked {blocked:.0f} steps" if blocked >= 0.5 else ""
            cells.append(_fmt(bootstrap_ci(vals, n_resamples=5000), len(vals)) + extra)
        lines.append(f"| {method} | {n} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv=None) -> int:
    from irl_course.capstone.held_out import HELD_OUT_METHODS, HELD_OUT_TASKS, run_held_out

    ap = argparse.ArgumentParser(prog="python -m benchmarks.run_held_out", description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", nargs="+", choices=sorted(HELD_OUT_TASKS), default=list(HELD_OUT_TASKS))
    ap.add_argument("--methods", nargs="+", choices=HELD_OUT_METHODS, default=list(DEFAULT_METHODS))
    ap.add_argument("--viapoints", nargs="+", type=int, choices=(2, 4, 100), default=[2, 4])
    ap.add_argument("--seeds", type=int, default=3, help="seeds 0 .. K-1")
    ap.add_argument("--n-eval", type=int, default=20)
    ap.add_argument("--population", type=int, default=128, help="the planner's CEM population")
    ap.add_argument("--iterations", type=int, default=30, help="the planner's CEM iterations")
    ap.add_argument("--solver", choices=("planner", "ppo"), default="planner", help="for the learned rewards")
    ap.add_argument("--ppo-steps", type=int, default=None, help="PPO's budget (default: its chapter budget)")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "records" /
                                          f"held_out_{datetime.date.today().isoformat()}.jsonl"))
    ap.add_argument("--table", metavar="JSONL", help="print the table of these records and stop")
    args = ap.parse_args(argv)
    if args.table:
        print(table([json.loads(line) for line in Path(args.table).read_text().splitlines() if line.strip()]))
        return 0
    if args.seeds < 1 or args.n_eval < 1:
        ap.error("--seeds and --n-eval must be at least 1")
    out = Path(args.out)
    if not out.parent.is_dir():
        ap.error(f"--out {out}: the folder {out.parent} does not exist")
    done = {}
    if out.exists():
        for line in out.read_text().splitlines():
            if line.strip():
                r = json.loads(line)
                done[cell_key(r)] = r
    command = "python -m benchmarks.run_held_out " + " ".join(argv if argv is not None else os.sys.argv[1:])
    for seed in range(args.seeds):                 # seed by seed: a cut run leaves whole seeds
        for task in args.tasks:
            for n in args.viapoints:
                if n not in HELD_OUT_TASKS[task].viapoint_sets:
                    continue
                for method in args.methods:
                    reward = method not in ("promp", "bc")
                    solver = ("ppo" if method == "rl_ppo" else args.solver) if reward else ""
                    key = (task, method, n, seed, solver)
                    if key in done:
                        continue
                    kw = {}
                    if solver == "planner":
                        kw = dict(population=args.population, iterations=args.iterations)
                    elif solver == "ppo":
                        kw = dict(total_steps=args.ppo_steps)
                        if method != "rl_ppo":
                            kw["solver"] = "ppo"
                    r = run_held_out(method, n, seed, task, n_eval=args.n_eval, **kw)
                    r.pop("episodes", None)
                    r.update(solver=solver, command=command, population=kw.get("population"),
                             iterations=kw.get("iterations"), load_average=round(os.getloadavg()[0], 1))
                    with out.open("a", encoding="utf-8") as f:
                        f.write(json.dumps(r) + "\n")
                    done[key] = r
                    print(f"{task:16s} {method:11s} N={n} seed {seed}: success {r['success_rate']:.0%}, "
                          f"blocked {r['blocked_steps']:.1f}, final {100 * r['final_distance']:.1f} cm, "
                          f"{r['train_seconds']:.0f} s", flush=True)
    print(table([r for r in done.values() if r["task"] in args.tasks]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

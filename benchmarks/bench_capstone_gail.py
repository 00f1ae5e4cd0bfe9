"""GAIL on the meat-hook task (chapter 11), measured: ``python -m benchmarks.bench_capstone_gail --variant
continuous --steps 300000 --out outputs/gail_continuous.json``. One torch thread; prints the result without the
per-episode lists and writes the whole dict as JSON."""

from __future__ import annotations

import argparse
import json
import time

import torch

from irl_course.capstone.methods.gail import run_gail
from irl_course.capstone.protocol import human_reference


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--variant", choices=("continuous", "discrete"), default="continuous")
    ap.add_argument("--steps", type=int, default=300_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--viapoints", type=int, default=2)
    ap.add_argument("--n-actions", type=int, default=27)
    ap.add_argument("--eval-every", type=int, default=0, help="greedy evaluations during training (env return)")
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    res = run_gail(args.viapoints, args.seed, total_steps=args.steps, variant=args.variant,
                   n_actions=args.n_actions, eval_every=args.eval_every)
    res["total_wall_seconds"] = time.perf_counter() - t0
    res["human"] = human_reference()
    show = {k: v for k, v in res.items() if k not in ("episodes", "diagnostics")}
    show.update({k: v for k, v in res["diagnostics"].items() if not k.startswith("curve")})
    print(json.dumps(show, indent=1))
    if args.out:
        with open(args.out, "w", encoding="utf-8") as f:
            json.dump(res, f)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

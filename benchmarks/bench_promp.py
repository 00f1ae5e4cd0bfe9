"""Chapter 11's movement-primitive baseline (:mod:`irl_course.robot.movement_primitives`), measured (JSON lines).

One line per seed (0..4 by default): :func:`~irl_course.robot.movement_primitives.evaluate_promp`, a ProMP fitted
to the 10 shipped demonstrations and run in ``TCPMeatHookEnv`` from 20 unseen starts of the env's own start
sampler: success rate, discrete Fréchet and DTW distance to the nearest demonstration (with the human spread,
the median over pairs of demonstrations, and each demonstration's distance to its nearest other one), final
distance to the hook tip, path length, mean squared jerk (per step) and wall time. A last line summarises the
seeds: mean and range.

    python -m benchmarks promp
    python -m benchmarks.bench_promp --seeds 10 --viapoints 4
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from benchmarks._common import emit
from irl_course.robot.movement_primitives import evaluate_promp


def sig(x: float) -> float:
    """``x`` to 4 significant digits (jerk is ~1e-6, distances ~1e-2: a fixed number of decimals loses one)."""
    return float(f"{x:.4g}")


KEYS = ("success_rate", "frechet", "dtw", "final_distance", "path_length", "jerk", "steps")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="seeds 0 .. SEEDS-1 (default 5)")
    parser.add_argument("--n-eval", type=int, default=20, help="unseen starts per seed (default 20)")
    parser.add_argument("--viapoints", type=int, default=2, choices=(2, 4, 100))
    args = parser.parse_args([] if argv is None else argv)
    rows = []
    for seed in range(args.seeds):
        t0 = time.perf_counter()
        r = evaluate_promp(seed=seed, n_eval=args.n_eval, viapoints=args.viapoints)
        r.pop("episodes")
        r["wall_s"] = round(time.perf_counter() - t0, 2)
        rows.append(r)
        emit({"bench": "promp", **{k: (sig(v) if isinstance(v, float) else v) for k, v in r.items()}})
    summary = {k: {"mean": sig(np.mean([r[k] for r in rows])), "min": sig(np.min([r[k] for r in rows])),
                   "max": sig(np.max([r[k] for r in rows]))} for k in KEYS}
    emit({"bench": "promp_summary", "seeds": args.seeds, "n_eval": args.n_eval, "viapoints": args.viapoints,
          **summary, **{k: sig(rows[0][k]) for k in ("human_spread_frechet", "human_nearest_frechet",
                                                     "human_spread_dtw", "human_jerk")}})


if __name__ == "__main__":
    import sys

    main(sys.argv[1:])

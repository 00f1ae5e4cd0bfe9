"""The sweep runner's backends, timed on the same small grid (JSON lines).

The grid is 8 real trials: PPO on CartPole-v1 for ``--steps`` env steps (one torch thread each), seeds 0-7,
then 5 evaluation episodes. It runs three times into fresh record files: ``serial`` (one process),
``process`` (a local pool of ``--workers``) and ``ray`` (``--workers`` local Ray CPUs; skipped, and said so,
when Ray is not installed: ``pip install -e .[scale]``). One line per backend: wall-clock of the whole sweep
(start-up included), the trials' own CPU seconds, the speed-up over serial, and whether every trial's result
is the same as in the serial run (it should be: a trial seeds everything itself).

    python -m benchmarks sweep
    python -m benchmarks.bench_sweep --steps 25000 --workers 2
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from benchmarks._common import emit


def trial(steps: int, seed: int) -> dict:
    """One sweep trial: PPO's defaults on CartPole-v1 for ``steps`` steps; mean return of 5 greedy episodes."""
    import torch

    from irl_course.deep.ppo import ppo
    from irl_course.utils.envs import evaluate_policy

    torch.set_num_threads(1)
    result = ppo("CartPole-v1", total_steps=steps, seed=seed, progress=False, device="cpu")
    returns = evaluate_policy(result.policy, "CartPole-v1", 5, seed + 20_000, return_episode_returns=True)
    return {"final_return": float(returns.mean())}


def main(argv: list[str] | None = None) -> None:
    from irl_course.sweep import _ray_importable, sweep

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=8192, help="env steps per trial (the chapter's budget: 25000)")
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args([] if argv is None else argv)
    spec = {"target": "benchmarks.bench_sweep:trial", "settings": {"steps": [args.steps]}, "seeds": args.seeds}
    serial_wall, serial_results = None, None
    with tempfile.TemporaryDirectory() as tmp:
        for backend in ("serial", "process", "ray"):
            if backend == "ray" and not _ray_importable():
                emit({"benchmark": "sweep", "backend": "ray", "skipped": "Ray is not installed (pip install -e .[scale])"})
                continue
            out = Path(tmp) / f"{backend}.jsonl"
            start = time.perf_counter()
            records = sweep(spec, out=out, backend=backend, workers=1 if backend == "serial" else args.workers,
                            progress=False)
            wall = time.perf_counter() - start
            results = [json.dumps(r["result"], sort_keys=True) for r in records]
            if backend == "serial":
                serial_wall, serial_results = wall, results
            emit({"benchmark": "sweep", "backend": backend, "workers": 1 if backend == "serial" else args.workers,
                  "trials": len(records), "ok": sum(r["status"] == "ok" for r in records),
                  "steps_per_trial": args.steps, "wall_s": round(wall, 1),
                  "trial_cpu_s": round(sum(r.get("cpu_s") or 0.0 for r in records), 1),
                  "speedup_vs_serial": round(serial_wall / wall, 2),
                  "same_results_as_serial": results == serial_results})


if __name__ == "__main__":
    import sys

    main(sys.argv[1:])

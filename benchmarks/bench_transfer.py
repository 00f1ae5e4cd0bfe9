"""Does pre-training in the TCP simulation save PyBullet steps? (thesis §7.4, Figure 7.9)

    python benchmarks/bench_transfer.py [--save] [--pretrain N] [--finetune N] [seed ...]   # default seeds 0 1 2
    python -m benchmarks transfer                                                          # seeds 0 1 2

For each seed, one JSON line: the PyBullet env steps until the success rate of 10 deterministic evaluation
episodes (random goals, success within 0.05 m) first reaches 0.9 and 0.5, with and without
``--pretrain`` TCP-simulation steps before, the success rates at PyBullet step 0 and at the end, and the
training wall-clock spent in each simulator (env steps + DDPG updates, evaluations excluded). Both arms get
the same ``--finetune`` PyBullet steps. ``--save`` writes the curves to
``irl_course/data/transfer_curves.npz`` for notebook 10.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks._common import emit
from irl_course.robot.envs.transfer import (
    TOLERANCE,
    pretrain_finetune,
    train_from_scratch,
)
from irl_course.utils.atomic import savez_atomic

OUT = ROOT / "irl_course" / "data" / "transfer_curves.npz"


def run(seeds, *, pretrain: int = 8_000, finetune: int = 6_000, eval_every: int = 1_000, save: bool = False):
    torch.set_num_threads(1)
    curves = {}
    for seed in seeds:
        pre = pretrain_finetune(pretrain_steps=pretrain, finetune_steps=finetune, seed=seed, eval_every=eval_every)
        base = train_from_scratch(steps=finetune, seed=seed, eval_every=eval_every)
        emit({"bench": "transfer", "seed": seed, "tolerance_m": TOLERANCE, "pretrain_tcp_steps": pretrain,
              "pybullet_steps": finetune,
              "steps_to_0.9": {"pretrained": pre.steps_to(0.9), "scratch": base.steps_to(0.9)},
              "steps_to_0.5": {"pretrained": pre.steps_to(0.5), "scratch": base.steps_to(0.5)},
              "success_at_0": {"pretrained": float(pre.success_rate[0]), "scratch": float(base.success_rate[0])},
              "success_final": {"pretrained": float(pre.success_rate[-1]), "scratch": float(base.success_rate[-1])},
              "tcp_success_final": float(pre.pretrain["success_rate"][-1]),
              "seconds": {"pretrained": {k: round(v, 2) for k, v in pre.seconds.items()},
                          "scratch": {k: round(v, 2) for k, v in base.seconds.items()}},
              "note": "wall-clock under CPU contention (2 shared cores)"})
        for arm, h in (("pretrained", pre), ("scratch", base)):
            curves[f"{arm}_seed{seed}_steps"] = h.eval_steps
            curves[f"{arm}_seed{seed}_success"] = h.success_rate
            curves[f"{arm}_seed{seed}_distance"] = h.final_distance
            curves[f"{arm}_seed{seed}_seconds"] = np.array([h.seconds["tcp"], h.seconds["pybullet"]])
    if save:
        savez_atomic(OUT, seeds=np.array(seeds), pretrain_steps=pretrain, tolerance=TOLERANCE, **curves)
        print(f"wrote {OUT}", file=sys.stderr)
    return curves


def main(argv: list[str] | None = None) -> None:
    argv = [] if argv is None else list(argv)
    save = "--save" in argv
    opts = {"pretrain": 8_000, "finetune": 6_000}
    seeds = []
    it = iter(a for a in argv if a != "--save")
    for a in it:
        if a.startswith("--"):
            key = a[2:]
            if key not in opts:
                raise SystemExit(f"unknown option {a}; known: --save, --pretrain N, --finetune N")
            opts[key] = int(next(it))
        else:
            seeds.append(int(a))
    run(seeds or [0, 1, 2], save=save, **opts)


if __name__ == "__main__":
    main(sys.argv[1:])

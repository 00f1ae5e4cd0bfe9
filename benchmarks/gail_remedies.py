"""Remedies for GAIL stalling on fixed-horizon CartPole (chapter 07): one sweep trial per (variant, seed).

On some seeds GAIL on ``fixed_horizon("CartPole-v1", 500)`` sits for the whole budget on a policy that drops the
pole after ~50 steps: D rejects every policy pair, and the reward -log(1 - D) = softplus(logit) ~ 0 there gives
the policy almost no signal. Each variant changes one thing against ``baseline`` (gail()'s CartPole defaults,
``HYPERPARAMETERS["CartPole-v1"]``):

* ``logit``: the reward log D - log(1 - D) = logit, which does not vanish where D is sure;
* ``label_smoothing``: D trained towards labels 0.9 / 0.1 (``d_label_smoothing=0.1``), so its logits stay finite;
* ``spectral_norm``: every layer of D spectrally normalised (``d_spectral_norm=True``): a D with bounded slope;
* ``entropy``: an entropy bonus on the policy (PPO's ``ent_coef=0.01``; Ho & Ermon's lambda H(pi)).

The run is chapter 07's live CartPole GAIL run at the benchmark's budget: the first 10 expert trajectories,
200k env steps, a greedy 5-episode evaluation on plain CartPole-v1 every 10,240 steps (``first_solve_step``: the
first at or above 0.9 x the expert's 500 = 450). ``final_return`` / ``best_return`` judge ``result.policy`` and
``result.best_policy`` on 20 held-out episodes (:func:`irl_course.evaluate_policy` at its default seed, reset seeds the
training evaluations and the expert never used). ``wall_s`` / ``cpu_s``: training only.

Run (resumable; one torch thread, lowest priority)::

    nice -n 19 env OMP_NUM_THREADS=1 .venv/bin/python -m irl_course sweep benchmarks/gail_remedies.json \\
        --out /work/gail_runs/remedies.jsonl --workers 1 --backend serial
    .venv/bin/python -m benchmarks.gail_remedies --table /work/gail_runs/remedies.jsonl
"""

from __future__ import annotations

import argparse
import json

import numpy as np

TARGET = 450.0          # 0.9 x the shipped expert's return of 500
VARIANTS = {            # gail() keywords on top of HYPERPARAMETERS["CartPole-v1"]
    "baseline": {},
    "logit": dict(reward="logit"),
    "label_smoothing": dict(d_label_smoothing=0.1),
    "spectral_norm": dict(d_spectral_norm=True),
    "entropy": dict(ent_coef=0.01),
}


def trial(variant: str, seed: int, total_steps: int = 200_000, n_demos: int = 10, eval_every: int = 10_240,
          eval_episodes: int = 5) -> dict:
    """One GAIL run of ``variant`` (a key of :data:`VARIANTS`) on fixed-horizon CartPole; the sweep target."""
    import torch

    from irl_course.irl.bc import first_episodes
    from irl_course.irl.experts import load_expert
    from irl_course.irl.gail import HYPERPARAMETERS, gail
    from irl_course.irl.wrappers import fixed_horizon
    from irl_course.utils.envs import evaluate_policy

    if variant not in VARIANTS:
        raise ValueError(f"variant must be one of {sorted(VARIANTS)}, got {variant!r}")
    torch.set_num_threads(1)
    demos = first_episodes(load_expert("cartpole"), n_demos)
    result = gail(fixed_horizon("CartPole-v1", 500), demos, total_steps=total_steps, seed=seed,
                  eval_env="CartPole-v1", eval_every=eval_every, eval_episodes=eval_episodes, progress=False,
                  **{**HYPERPARAMETERS["CartPole-v1"], **VARIANTS[variant]})
    h = result.history
    hit = np.flatnonzero(h["eval_mean"] >= TARGET)
    final = evaluate_policy(result.policy, "CartPole-v1", 20, return_episode_returns=True)
    best = evaluate_policy(result.best_policy, "CartPole-v1", 20, return_episode_returns=True)
    tail = slice(-10, None)  # the last 10 iterations: is D still rejecting every policy pair?
    return {"variant": variant, "n_demos": n_demos, "env_steps": int(result.env_steps), "target": TARGET,
            "final_return": float(final.mean()), "best_return": float(best.mean()),
            "solved_final": bool(final.mean() >= TARGET), "solved_best": bool(best.mean() >= TARGET),
            "first_solve_step": int(h["eval_steps"][hit[0]]) if hit.size else None,
            "best_eval_step": h["best_eval_step"], "best_eval_return": float(h["best_eval_return"]),
            "eval_steps": h["eval_steps"], "eval_returns": h["eval_mean"],
            "late_d_acc_policy": float(np.mean(h["d_acc_policy"][tail])),
            "late_gail_reward": float(np.mean(h["gail_reward"][tail])),
            "wall_s": round(result.train_seconds, 1), "cpu_s": round(result.cpu_seconds, 1)}


def table(path: str) -> str:
    """A markdown table of the records in ``path``: per variant, each seed's final / best held-out return, how
    many seeds solved (>= 450), the first-solve steps and the median CPU seconds per run."""
    from irl_course.sweep import load_records
    from irl_course.utils.tables import markdown_table

    rows: dict[str, dict[int, dict]] = {}
    for rec in load_records(path):
        if rec.get("status") == "ok":
            rows.setdefault(rec["settings"]["variant"], {})[rec["seed"]] = rec["result"]
    seeds = sorted({s for by_seed in rows.values() for s in by_seed})
    head = ["variant", *(f"seed {s} final / best" for s in seeds), "solved final", "solved best",
            "first >= 450 (k steps)", "CPU s"]
    body = []
    for variant in [v for v in VARIANTS if v in rows] + sorted(set(rows) - set(VARIANTS)):
        by_seed = rows[variant]
        runs = [by_seed[s] for s in seeds if s in by_seed]
        cells = [f"{by_seed[s]['final_return']:.0f} / {by_seed[s]['best_return']:.0f}" if s in by_seed else "–"
                 for s in seeds]
        first = " / ".join("–" if s not in by_seed else "never" if by_seed[s]["first_solve_step"] is None
                           else f"{by_seed[s]['first_solve_step'] / 1000:.0f}" for s in seeds)
        body.append([variant, *cells, f"{sum(r['solved_final'] for r in runs)} of {len(runs)}",
                     f"{sum(r['solved_best'] for r in runs)} of {len(runs)}", first,
                     f"{np.median([r['cpu_s'] for r in runs]):.0f}"])
    return markdown_table(head, body)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--table", metavar="JSONL", help="print the table of a sweep's records")
    parser.add_argument("--trial", nargs=2, metavar=("VARIANT", "SEED"), help="run one trial and print it")
    args = parser.parse_args(argv)
    if args.table:
        print(table(args.table))
    elif args.trial:
        result = trial(args.trial[0], int(args.trial[1]))
        print(json.dumps({k: v for k, v in result.items() if k not in ("eval_steps", "eval_returns")}))
    else:
        parser.print_help()


if __name__ == "__main__":
    main()

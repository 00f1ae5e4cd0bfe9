"""Regenerate chapter 11's results table: the grid of benchmarks/capstone_grid.json through the sweep runner.

    .venv/bin/python -m benchmarks.make_capstone_results                      # run (or resume) the grid, 2 workers
    .venv/bin/python -m benchmarks.make_capstone_results --workers 1
    .venv/bin/python -m benchmarks.make_capstone_results --trials T.jsonl --no-run   # only summarise T.jsonl

The trials go to ``outputs/capstone_trials.jsonl`` (resumable: a rerun skips finished trials); the summary is
written to ``irl_course/data/capstone_results.json`` (per-trial measures without the per-episode lists, one
row per method x N x mu source with means and 95 % bootstrap intervals over seeds, the human reference, the
machine and the command) and ``irl_course/data/capstone_results.md`` (the table). Measured on the 2-core
machine of this course; the summed wall-clock of the trials is in the JSON (`meta.wall_s_total`).
"""

from __future__ import annotations

import argparse
import datetime
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks._common import machine  # noqa: E402
from irl_course.robot import capstone as cap  # noqa: E402
from irl_course.sweep import load_records, sweep  # noqa: E402
from irl_course.utils.atomic import atomic_write  # noqa: E402

SPEC = ROOT / "benchmarks" / "capstone_grid.json"
KEEP = ("method", "viapoints", "seed", "mu_source", "network", "variant", "n_actions", "planner", "stage", "weights", "weights_history", "mu_expert",
        "mu_history") + cap.SUMMARY_METRICS + ("steps", "train_env_steps", "before_ur5_success_rate",
                                               "before_ur5_contact_rate", "before_ur5_final_distance",
                                               "before_ur5_contact_steps", "ur5_contact_steps", "ur5_final_distance",
                                               "finetune_steps", "contact_penalty")


def compact(records: list[dict]) -> list[dict]:
    """The ok trials' results, without the per-episode lists."""
    return [{k: r["result"][k] for k in KEEP if k in r["result"]} for r in records if r["status"] == "ok"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--trials", nargs="+", default=[str(ROOT / "outputs" / "capstone_trials.jsonl")],
                    help="the records file the grid runs into (first); more files are only read")
    ap.add_argument("--spec", default=str(SPEC))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--no-run", action="store_true", help="only summarise the trials file")
    ap.add_argument("--legacy-planner", nargs="*", default=[], metavar="FILE",
                    help="trial files run with the first planner (straight-line start only): their planner-based "
                         "cells are kept as separate rows marked 'planner v1' where the current planner has fewer "
                         "than 3 seeds")
    ap.add_argument("--out", default=str(cap.RESULTS_PATH))
    args = ap.parse_args(argv)
    Path(args.trials[0]).parent.mkdir(parents=True, exist_ok=True)
    if not args.no_run:
        sweep(args.spec, out=args.trials[0], workers=args.workers)
    records = [r for path in args.trials for r in load_records(path)]
    planner_based = {"rl_planner", "lp_irl", "projection", "max_margin"}
    # a legacy cell gives way once the current planner has measured it on 3 seeds or more (intervals start there)
    counts: dict[tuple, int] = {}
    for r in records:
        if r["status"] == "ok":
            k = (r["result"]["method"], str(r["result"]["viapoints"]), r["result"].get("mu_source", ""),
                 r["result"].get("stage", "tcp"))
            counts[k] = counts.get(k, 0) + 1
    current = {k for k, n in counts.items() if n >= 3}
    for path in args.legacy_planner:
        for r in load_records(path):
            res = r["result"] or {}
            key = (res.get("method"), str(res.get("viapoints")), res.get("mu_source", ""), res.get("stage", "tcp"))
            if r["status"] == "ok" and res.get("method") in planner_based and key not in current:
                res["planner"] = "planner v1"
                records.append(r)
    trials = compact(records)
    failed = [r for r in records if r["status"] != "ok"]
    out = {"trials": trials, "summary": cap.summarise(trials), "human": cap.human_reference(),
           "failed": [{"settings": r["settings"], "seed": r["seed"], "error": (r["error"] or "")[-300:]} for r in failed],
           "meta": {"date": datetime.date.today().isoformat(), "machine": machine(),
                    "command": "python -m benchmarks.make_capstone_results", "spec": json.loads(Path(args.spec).read_text()),
                    "wall_s_total": round(sum(r["wall_s"] for r in records), 1)}}
    path = Path(args.out)
    with atomic_write(path, "w") as f:
        json.dump(out, f, indent=1)
    with atomic_write(path.with_suffix(".md"), "w") as f:
        f.write(cap.markdown_table(out["summary"]) + "\n")
    print(cap.markdown_table(out["summary"]))
    print(f"{len(trials)} trials ok, {len(failed)} failed; wrote {path} and {path.with_suffix('.md')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

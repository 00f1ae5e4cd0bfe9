"""Regenerate chapter 11's results table: the grid of benchmarks/capstone_grid.json through the sweep runner.

    .venv/bin/python -m benchmarks.make_capstone_results                      # run (or resume) the grid, 2 workers
    .venv/bin/python -m benchmarks.make_capstone_results --workers 1
    .venv/bin/python -m benchmarks.make_capstone_results --trials T.jsonl --no-run   # only summarise T.jsonl
    .venv/bin/python -m benchmarks.make_capstone_results --trials NEW.jsonl --no-run --shipped   # add to the shipped table

The trials go to ``outputs/capstone_trials.jsonl`` (resumable: a rerun skips finished trials); the summary is
written to ``irl_course/data/capstone_results.json`` (per-trial measures without the per-episode lists, one
row per method x N x mu source with means and 95 % bootstrap intervals over seeds, the human reference, the
machine and the command) and ``irl_course/data/capstone_results.md`` (the table). Measured on the 2-core
machine of this course; the summed wall-clock of the trials is in the JSON (`meta.wall_s_total`).

``--shipped`` starts from the trials already in the results file (``--out``), so that a few new cells can be
added without the records files of the earlier runs (the sweep's records stay on the machine that ran them;
the shipped JSON keeps every trial's measures). A new trial with the same identity (:data:`IDENTITY`: method,
viapoints, seed, mu source, network, variant, ...) replaces the shipped one. The JSON is written one trial per
line, so that a regenerated table reads as a short diff.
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
from irl_course.capstone import grid, protocol  # noqa: E402
from irl_course.sweep import load_records, sweep  # noqa: E402
from irl_course.utils.atomic import atomic_write  # noqa: E402

SPEC = ROOT / "benchmarks" / "capstone_grid.json"
KEEP = ("method", "viapoints", "seed", "mu_source", "network", "variant", "n_actions", "planner", "stage", "weights",
        "weights_history", "mu_expert", "mu_history", "action_spread", "paths_fingerprint", "curve") + grid.SUMMARY_METRICS + ("steps", "train_env_steps", "before_ur5_success_rate",
                                               "before_ur5_contact_rate", "before_ur5_final_distance",
                                               "before_ur5_contact_steps", "ur5_contact_steps", "ur5_final_distance",
                                               "finetune_steps", "contact_penalty")


# what makes two trials the same cell and seed (the compact trials keep no settings dict)
IDENTITY = ("method", "viapoints", "seed", "mu_source", "network", "variant", "n_actions", "planner", "stage")


def identity(trial: dict) -> tuple:
    return tuple(str(trial.get(k)) for k in IDENTITY)


def recount_planner_steps(trial: dict) -> dict:
    """A shipped trial of the planner (or an IRL loop with the planner in it) with ``train_env_steps`` as the
    current count gives it: trials recorded before the count was fixed show half the model steps. The
    planner's model steps: starting guesses x population x iterations x T per start, for the 20 evaluation
    starts, plus one solve from the 10 demonstration starts per IRL iteration and one more for pi_0."""
    from irl_course.capstone.methods.planner import _model_steps

    planner_loop = trial["method"] in ("lp_irl", "projection", "max_margin") and not trial.get("network")
    if trial.get("stage", "tcp") != "tcp" or trial.get("planner") or not (trial["method"] == "rl_planner" or planner_loop):
        return trial
    steps = _model_steps({}, 20)
    if planner_loop:
        steps += (len(trial.get("weights_history") or []) + 1) * _model_steps({}, 10)
    return dict(trial, train_env_steps=int(steps))


def merge_shipped(shipped: list[dict], new: list[dict]) -> list[dict]:
    """The shipped trials with every one that a new trial of the same :func:`identity` replaces left out,
    then the new trials."""
    replaced = {identity(t) for t in new}
    return [t for t in shipped if identity(t) not in replaced] + new


def round_floats(value, digits: int = 6):
    """``value`` with every float rounded to ``digits`` significant digits (a micrometre on a metre, a
    millisecond on a 1,000-second run): the shipped JSON then holds what the table can show, at half the size."""
    if isinstance(value, float):
        return float(f"{value:.{digits}g}")
    if isinstance(value, list):
        return [round_floats(v, digits) for v in value]
    if isinstance(value, dict):
        return {k: round_floats(v, digits) for k, v in value.items()}
    return value


def dump_one_trial_per_line(out: dict, f) -> None:
    """``json.dump(out, f, indent=1)``, but each trial on one line (its weight lists are long)."""
    f.write("{\n")
    keys = list(out)
    for i, key in enumerate(keys):
        end = ",\n" if i < len(keys) - 1 else "\n"
        if key == "trials":
            body = ",\n".join("  " + json.dumps(t) for t in out[key])
            f.write(f' "trials": [\n{body}\n ]{end}')
        else:
            f.write(f" {json.dumps(key)}: " + json.dumps(out[key], indent=1).replace("\n", "\n ") + end)
    f.write("}\n")


def compact(records: list[dict]) -> list[dict]:
    """The ok trials' results, without the per-episode lists, with the CPU seconds the sweep measured for the
    whole trial (``cpu_s``: training, evaluation and everything else; the wall-clock ``train_seconds`` grows
    when other jobs share the cores, CPU seconds much less)."""
    return [{**{k: r["result"][k] for k in KEEP if k in r["result"]},
             **({"cpu_s": r["cpu_s"]} if r.get("cpu_s") is not None else {})}
            for r in records if r["status"] == "ok"]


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
    ap.add_argument("--out", default=str(grid.RESULTS_PATH))
    ap.add_argument("--shipped", action="store_true",
                    help="start from the trials in --out (the shipped table); new trials of the same cell and seed "
                         "replace them")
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
    trials = [round_floats(t) for t in compact(records)]
    wall_before = 0.0
    if args.shipped:
        before = json.loads(Path(args.out).read_text())
        trials = merge_shipped([recount_planner_steps(round_floats(t)) for t in before["trials"]], trials)
        wall_before = before["meta"].get("wall_s_total", 0.0)
    failed = [r for r in records if r["status"] != "ok"]
    out = {"trials": trials, "summary": grid.summarise(trials), "human": protocol.human_reference(),
           "failed": [{"settings": r["settings"], "seed": r["seed"], "error": (r["error"] or "")[-300:]} for r in failed],
           "meta": {"date": datetime.date.today().isoformat(), "machine": machine(),
                    "command": "python -m benchmarks.make_capstone_results", "spec": json.loads(Path(args.spec).read_text()),
                    "wall_s_total": round(wall_before + sum(r["wall_s"] for r in records), 1)}}
    path = Path(args.out)
    with atomic_write(path, "w") as f:
        dump_one_trial_per_line(out, f)
    with atomic_write(path.with_suffix(".md"), "w") as f:
        f.write(grid.markdown_table(out["summary"]) + "\n")
    print(grid.markdown_table(out["summary"]))
    print(f"{len(trials)} trials ok, {len(failed)} failed; wrote {path} and {path.with_suffix('.md')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

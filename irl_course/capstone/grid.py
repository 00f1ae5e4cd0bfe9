"""Chapter 11's grid: one cell is a method x a viapoint set N x a seed (:func:`run_cell`), every cell measured
the same way (:mod:`~irl_course.capstone.protocol`); then summaries over seeds, the table and the CLI.

The methods (:data:`METHODS`; their modules in :mod:`irl_course.capstone.methods`):

* ``rl_planner`` - the thesis's hand-made reward -(d_g + sum d_v) optimised by the trajectory optimiser:
  test-time optimisation with the exact model, from the "from above" initial guess, per evaluation start -
  the optimal-agent reference, not a learner;
* ``rl_ppo`` - the same reward learned by PPO, configured as an RL engineer would (unit actions,
  normalised observations and rewards);
* ``rl_ddpg`` - the same reward learned by DDPG as the thesis ran it (§8.2), or with a larger network;
* ``lp_irl`` - sampled LP IRL (thesis Algorithm 4) with a solver in the loop;
* ``projection`` / ``max_margin`` - apprenticeship learning (Algorithm 5), a solver in the loop;
* ``gail`` - GAIL on the demonstrations, continuous or discretised as in thesis §8.3;
* ``bc`` - behaviour cloning, the floor every imitation method must beat;
* ``promp`` - a probabilistic movement primitive, the classical learning-from-demonstration answer.

Trials whose actions are constant are flagged by the table and left out of its means
(:func:`~irl_course.capstone.protocol.degenerate_reason`), with the count shown; so are trials whose
paths are bit-identical to another trial's of a different setting.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Sequence

import numpy as np

from irl_course.capstone.methods.ddpg import run_finetune, run_rl_ddpg
from irl_course.capstone.methods.imitation import run_bc, run_promp
from irl_course.capstone.methods.irl_loop import MU_SOURCES, run_irl
from irl_course.capstone.methods.planner import run_rl_planner
from irl_course.capstone.methods.transfer import run_transfer
from irl_course.capstone.protocol import N_EVAL, VIAPOINT_SETS, degenerate_reason, human_reference
from irl_course.capstone.results import RESULTS_PATH, load_results
from irl_course.utils.stats import bootstrap_ci

METHODS = ("rl_planner", "rl_ppo", "rl_ddpg", "lp_irl", "projection", "max_margin", "gail", "bc", "promp")
STAGES = ("tcp", "ur5", "ur5_finetune", "ur5_physics")


def run_cell(method: str, viapoints=2, seed: int = 0, stage: str = "tcp", **kwargs) -> dict:
    """One cell of the grid: ``method`` (:data:`METHODS`) x ``viapoints`` x ``seed``, as a JSON-able dict.
    ``stage="ur5"``: the method's TCP paths replayed on the PyBullet UR5 too (:func:`run_transfer`; for
    ``gail``, its policy trained in TCP run on the UR5, ``run_gail(ur5=True)``);
    ``stage="ur5_finetune"`` (``rl_ddpg`` only): pre-trained in TCP, fine-tuned on the UR5 (:func:`run_finetune`);
    ``stage="ur5_physics"``: the motor-driven UR5 at 240 Hz picks the meat, carries it along the method's TCP path
    (or runs its policy) and hangs it (:func:`~irl_course.capstone.physics_stage.run_physical`, adding
    ``physical_success_rate`` and ``tracking_error_mm``); ``task=NAME`` measures the method on a held-out task
    (:data:`irl_course.capstone.held_out.HELD_OUT_TASKS`) without new demonstrations."""
    from irl_course.capstone.methods.ppo import run_rl_ppo

    runners = {"rl_planner": run_rl_planner, "rl_ppo": run_rl_ppo, "bc": run_bc, "promp": run_promp}
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if stage not in STAGES:
        raise ValueError(f"stage must be one of {STAGES}, got {stage!r}")
    if not (isinstance(viapoints, (int, np.integer)) and int(viapoints) in VIAPOINT_SETS):
        raise ValueError(f"viapoints must be one of {VIAPOINT_SETS} (thesis §8.2), got {viapoints!r}")
    task = kwargs.pop("task", None)
    if task is not None:                    # what a learned reward buys: the same method on a changed task
        from irl_course.capstone.held_out import run_held_out

        if stage != "tcp":
            raise ValueError(f"task={task!r} is measured in the TCP simulation (stage 'tcp'), not {stage!r}")
        out = run_held_out(method, viapoints, seed, task, **kwargs)
        out.setdefault("method", method)
        out.update(viapoints=viapoints, seed=int(seed), stage=stage, task=task)
        return out
    if stage == "ur5_physics":              # the motor-driven UR5 picks the meat and hangs it
        from irl_course.capstone.physics_stage import run_physical

        out = run_physical(method, viapoints, seed, **kwargs)
    elif stage == "ur5_finetune":
        if method != "rl_ddpg":
            raise ValueError(f"stage='ur5_finetune' fine-tunes DDPG (method 'rl_ddpg'), not {method!r}")
        out = run_finetune(viapoints, seed, **kwargs)
    elif method == "gail":                    # stage "ur5": GAIL's policy network itself, run on the UR5 too
        from irl_course.capstone.methods.gail import run_gail

        out = run_gail(viapoints, seed, ur5=stage == "ur5", **kwargs)
        out.pop("diagnostics", None)
    elif stage == "ur5":
        out = run_transfer(method, viapoints, seed, **kwargs)
    elif method in runners:
        out = runners[method](viapoints, seed, **kwargs)
    elif method in ("lp_irl", "projection", "max_margin"):
        out = run_irl(method, viapoints, seed, **kwargs)
    else:
        out = run_rl_ddpg(viapoints, seed, **kwargs)
    out.setdefault("method", method)
    out.update(viapoints=viapoints, seed=int(seed), stage=stage)
    return out


# -- aggregating ------------------------------------------------------------------------------------------
SUMMARY_METRICS = ("success_rate", "frechet", "dtw", "final_distance", "path_length", "jerk", "train_seconds",
                   "train_env_steps", "ur5_success_rate", "ur5_contact_rate", "physical_success_rate",
                   "physical_contact_rate", "tracking_error_mm", "train_cpu_seconds")
PLANNER_LABEL = "optimal-agent reference: test-time optimisation with the exact model, from-above guess, per start"


def trial_fingerprint(record: dict) -> str:
    """What two trials share if they played the same paths: the paths' hash where the trial has one
    (:func:`~irl_course.capstone.protocol.paths_fingerprint`), else its end-point measures to 6 digits (a
    trial recorded before the hash was kept)."""
    if record.get("paths_fingerprint"):
        return str(record["paths_fingerprint"])
    return "|".join(f"{float(record.get(k, float('nan'))):.6g}" for k in ("final_distance", "jerk", "path_length", "dtw"))


def flag_degenerate(records: Sequence[dict]) -> list[str | None]:
    """Per trial, why it is left out of the table's means, or None: constant actions
    (:func:`~irl_course.capstone.protocol.degenerate_reason`), or paths identical to those of a trial with
    another N, seed, mu source or setting (a learner that plays the same saturated action from every start
    and under every reward). Two methods that end on the same reward in the same cell (projection and
    max-margin, say) play the same paths too: that is one experiment shown twice (:func:`summarise` merges
    the rows), not a degenerate run. Only learners are compared (:func:`_is_learner`)."""
    contexts: dict[str, set] = {}
    for r in records:        # a UR5 stage replays its TCP trial's policy: the same paths are expected there
        cell = (r.get("viapoints"), r.get("seed"), r.get("mu_source"), _group_key(r)[3])
        contexts.setdefault(trial_fingerprint(r), set()).add(cell)
    out = []
    for r in records:
        reason = degenerate_reason(r)
        if reason is None and _is_learner(r) and len(contexts[trial_fingerprint(r)]) > 1:
            reason = "paths identical to another trial's"
        out.append(reason)
    return out


def _is_learner(r: dict) -> bool:
    """A trial whose paths come from a trained policy (RL, GAIL, or an IRL loop with a learner in it); the
    planner, the ProMP and BC are deterministic given the seed's starts and are not compared."""
    return r.get("method") in ("rl_ddpg", "rl_ppo", "gail") or bool(r.get("network"))


def _group_key(r: dict) -> tuple:
    # DDPG's net (and its update rate), GAIL's variant, LP IRL's pick, an older planner; the fine-tuning
    # stage names itself
    variant = None if r.get("stage") == "ur5_finetune" else r.get("variant")
    task = f"held-out task {r['task']}" if r.get("task") else None
    setting = ", ".join(p for p in (r.get("network"), variant, r.get("planner"), task) if p)
    return (str(r["viapoints"]), r["method"], r.get("mu_source", ""), setting, r.get("stage", "tcp"))


def summarise(records: Sequence[dict], metrics: Sequence[str] = SUMMARY_METRICS) -> list[dict]:
    """One row per (method, mu_source, setting (DDPG's network, GAIL's variant or an older planner), stage,
    viapoints): n seeds and, per metric, mean with a 95 % bootstrap interval over the seeds (NaNs where a
    record lacks the metric, e.g. UR5 measures of a TCP run). Degenerate trials (:func:`flag_degenerate`) are
    left out of the means and counted in ``excluded`` (with their reasons). Two rows whose trials measured the
    same numbers seed for seed (e.g. projection and max-margin when both end on the same reward) are one
    experiment: they are merged into one row naming both methods."""
    flags = flag_degenerate(records)
    groups: dict[tuple, list[tuple[dict, str | None]]] = {}
    for r, flag in zip(records, flags):
        groups.setdefault(_group_key(r), []).append((r, flag))
    rows = []
    for (n, method, source, setting, stage), recs in sorted(
            groups.items(), key=lambda kv: (int(kv[0][0]) if kv[0][0].isdigit() else 10**6,) + kv[0][1:]):
        kept = [r for r, flag in recs if flag is None]
        reasons = sorted({flag for _, flag in recs if flag})
        row = {"method": method, "mu_source": source, "setting": setting, "stage": stage, "viapoints": n,
               "seeds": len(kept), "excluded": len(recs) - len(kept), "excluded_reasons": reasons,
               "_signature": tuple(sorted((r.get("seed"), trial_fingerprint(r), round(float(r["success_rate"]), 6))
                                          for r, _ in recs))}
        for m in metrics:
            values = [r[m] for r in kept if m in r]
            row[m] = tuple(float(v) for v in bootstrap_ci(values, n_resamples=5000))
        rows.append(row)
    merged, seen = [], {}
    for row in rows:                       # one experiment shown twice: merge rows with the same trials
        key = (row["viapoints"], row["mu_source"], row["setting"], row["stage"], row.pop("_signature"))
        if key in seen and row["method"] != seen[key]["method"]:
            seen[key]["method"] = " = ".join(sorted({*seen[key]["method"].split(" = "), row["method"]}))
            continue
        seen[key] = row
        merged.append(row)
    return merged


def row_name(r: dict) -> str:
    """A summary row's label: method, mu source, setting and stage."""
    stage = {"ur5": " → UR5", "ur5_finetune": " → UR5, fine-tuned there",
             "ur5_physics": " → physical UR5 (meat picked and hung)"}.get(r.get("stage"), "")
    setting = r["setting"]
    if r["method"] == "rl_planner" and not setting:
        setting = "reference: test-time optimisation with the exact model, from-above guess, per start"
    return (r["method"] + (f" ({r['mu_source']})" if r["mu_source"] else "") + (f" ({setting})" if setting else "")
            + stage)


def markdown_table(rows: Sequence[dict]) -> str:
    """The summary as a markdown table (distances in cm, success in %): means with their 95 % bootstrap
    interval over seeds from 3 seeds on (a percentile bootstrap over 5 seeds covers somewhat less than 95 %).
    ``rl_planner`` is the optimal-agent reference (:data:`PLANNER_LABEL`), not a learner; trials left out as
    degenerate are counted in the seeds column ("3 (+2 excluded: constant actions)")."""
    head = ("| N | method | seeds | success % | Fréchet to nearest demo (cm) | DTW (m) | final distance (cm) "
            "| path (m) | jerk (m²/step⁶) | train s | train env steps | UR5 success % (physical: hung) "
            "| UR5 episodes with a contact % |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    lines = [head]
    for r in rows:
        few = r["seeds"] < 3      # a bootstrap interval over 1-2 seeds says nothing: the mean alone

        def fmt(t, scale=1.0, digits=1, few=few):
            m, lo, hi = (v * scale for v in t)
            if np.isnan(m):
                return "—"
            return f"{m:.{digits}f}" if few else f"{m:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"
        if r.get("stage") == "ur5_physics" and "physical_success_rate" in r:     # the meat really hung
            ur5 = f" | {fmt(r['physical_success_rate'], 100, 0)} | {fmt(r['physical_contact_rate'], 100, 0)} |"
        elif r.get("stage") in ("ur5", "ur5_finetune") and "ur5_success_rate" in r:
            ur5 = f" | {fmt(r['ur5_success_rate'], 100, 0)} | {fmt(r['ur5_contact_rate'], 100, 0)} |"
        else:
            ur5 = " | — | — |"
        seeds = str(r["seeds"])
        if r.get("excluded"):
            seeds += f" (+{r['excluded']} excluded: {'; '.join(r['excluded_reasons'])})"
        steps = r["train_env_steps"][0]
        lines.append(f"| {r['viapoints']} | {row_name(r)} | {seeds} | {fmt(r['success_rate'], 100, 0)} "
                     f"| {fmt(r['frechet'], 100)} | {fmt(r['dtw'], 1, 2)} | {fmt(r['final_distance'], 100)} "
                     f"| {fmt(r['path_length'], 1, 2)} | {r['jerk'][0]:.1e} | {fmt(r['train_seconds'], 1, 0)} "
                     f"| {'—' if np.isnan(steps) else f'{steps:.2g}'}" + ur5)
    return "\n".join(lines)


def _check_out(path: Path) -> str | None:
    """Why ``--out`` cannot take the records, or None: a folder, a missing parent folder, or an existing file
    that is not JSON lines of sweep records (appending would mix them)."""
    if path.is_dir():
        return f"--out {path} is a folder; give a .jsonl file for the records"
    if not path.parent.exists():
        return f"--out {path}: the folder {path.parent} does not exist"
    if path.exists() and path.stat().st_size:
        first = path.read_text(encoding="utf-8", errors="replace").lstrip().splitlines()[:1]
        try:
            ok = bool(first) and "trial_id" in json.loads(first[0])
        except (ValueError, TypeError):
            ok = False
        if not ok:
            return f"--out {path} exists and is not a JSON-lines records file of a sweep; refusing to append to it"
    return None


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m irl_course capstone``: run cells of the grid through the sweep runner (resumable, in
    parallel with ``--workers``), then print the table of every finished cell in ``--out``. Bad input gives
    one line and exit 2, with nothing written; a run in which a cell failed exits 1."""
    import argparse

    from irl_course.sweep import load_records, sweep
    from irl_course.utils.cli import program_name

    ap = argparse.ArgumentParser(prog=program_name("capstone"), description=(
        "Chapter 11: learn the meat-hook task from the expert. Runs method x viapoints x seed cells, measured on "
        f"{N_EVAL} unseen starts; without --method, every method of the grid but the slow learners. The whole "
        "shipped grid: python -m benchmarks.make_capstone_results."))
    ap.add_argument("--method", nargs="+", choices=METHODS,
                    default=[m for m in METHODS if m not in ("rl_ddpg", "rl_ppo", "gail")],
                    help="default: every method but the learners rl_ppo, rl_ddpg and gail (minutes per seed)")
    ap.add_argument("--viapoints", nargs="+", type=int, choices=VIAPOINT_SETS, default=[2, 4])
    ap.add_argument("--seeds", type=int, default=1, help="seeds 0 .. K-1 (default 1)")
    ap.add_argument("--mu-source", choices=MU_SOURCES, default="demos", help="the expert's mu for the IRL methods")
    ap.add_argument("--workers", type=int, default=1, help="cells run side by side (default 1)")
    ap.add_argument("--out", default="outputs/capstone_cells.jsonl", help="JSON-lines records (a rerun resumes)")
    args = ap.parse_args(argv)
    if args.seeds < 1:
        ap.error(f"--seeds must be at least 1, got {args.seeds}")
    if args.workers < 1:
        ap.error(f"--workers must be at least 1, got {args.workers}")
    out = Path(args.out)
    if out == Path("outputs/capstone_cells.jsonl"):
        out.parent.mkdir(parents=True, exist_ok=True)       # the default folder is the course's own
    problem = _check_out(out)
    if problem:
        ap.error(problem)
    irl = [m for m in args.method if m in ("lp_irl", "projection", "max_margin")]
    other = [m for m in args.method if m not in irl]
    grids = []
    if irl:
        grids.append({"settings": {"method": irl, "viapoints": args.viapoints, "mu_source": [args.mu_source]}})
    if other:
        grids.append({"settings": {"method": other, "viapoints": args.viapoints}})
    spec = {"target": "irl_course.capstone.grid:run_cell", "seeds": args.seeds, "grids": grids}
    sweep(spec, out=str(out), workers=args.workers)
    records = load_records(out)
    print(markdown_table(summarise([r["result"] for r in records if r["status"] == "ok"])))
    print(f"human demonstrations: median pairwise Fréchet {100 * human_reference()['human_spread_frechet']:.1f} cm")
    failed = [r for r in records if r["status"] != "ok"]
    if failed:
        print(f"{len(failed)} cell(s) failed; their errors are in {out}", file=__import__("sys").stderr)
        return 1
    return 0



__all__ = ["METHODS", "STAGES", "MU_SOURCES", "RESULTS_PATH", "run_cell", "summarise", "flag_degenerate",
           "markdown_table", "main", "load_results"]

"""Regenerate the meat-hook expert demonstrations (``irl_course/data/meat_hook_demos.npz``), their raw logs and
what the task takes from them (``irl_course/data/meat_hook_task.json``).

    .venv/bin/python -m benchmarks.make_meat_hook_demos               # stages 1-5 from the seed (default 0)
    .venv/bin/python -m benchmarks.make_meat_hook_demos --seed 3      # another seed
    .venv/bin/python -m benchmarks.make_meat_hook_demos --from-logs   # stages 3-5 only, from the shipped logs

The full run simulates the human and the VIVE (:mod:`irl_course.capstone.demonstrations`, stages 1-2), writes
the CSV logs to ``irl_course/data/meat_hook_logs/`` (``demo_00.csv`` ... in the VIVE world frame,
``calibration_robot.csv`` and ``calibration_tracker.csv``), then calibrates, maps and resamples from the
logs as read back (stages 3-5). ``--from-logs`` runs only stages 3-5, on the logs as they are: what one
would do with real recordings (the ground-truth paths are then stage 1 rerun from the artefact's seed).
Every file is written to a temporary name and renamed into place; the full run moves the new logs in
only after the demonstrations made from them pass validation, so a failing seed leaves the old logs.
Prints one JSON line: the true error of the demonstrations (mean / max mm from the true path), the
calibration's own error, the sizes and the time.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks._common import emit  # noqa: E402
from irl_course.capstone import demonstrations as mhd  # noqa: E402
from irl_course.robot import vive  # noqa: E402


def from_logs(log_dir: Path, artefact: Path, seed: int | None) -> mhd.MeatHookDemos:
    """Stages 3-5 on existing logs, with the seed and settings of the existing artefact (if readable)."""
    settings = mhd.PipelineSettings()
    if artefact.is_file():
        old = mhd.load_artefact(artefact)
        settings, seed = old.settings, old.seed if seed is None else seed
    seed = 0 if seed is None else seed
    paths, cal = mhd.demonstrations_from_logs(log_dir, settings)
    truth = mhd.ground_truth_demonstrations(settings, seed=mhd.stage_seeds(seed)["human"])
    return mhd.MeatHookDemos(paths, [d.positions.copy() for d in truth], cal.T_world_base,
                             vive.DEFAULT_T_WORLD_BASE.copy(), cal.X, vive.DEFAULT_X.copy(), seed, settings)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.make_meat_hook_demos", description=__doc__.split("\n\n")[0])
    p.add_argument("--seed", type=int, default=None, help="pipeline seed (default 0; with --from-logs: the artefact's)")
    p.add_argument("--from-logs", action="store_true", help="only stages 3-5, from the logs already in --logs")
    p.add_argument("--out", type=Path, default=mhd.ARTEFACT_PATH, help="the .npz to write")
    p.add_argument("--logs", type=Path, default=mhd.LOG_DIR, help="the folder of CSV logs")
    args = p.parse_args(argv)
    start = time.perf_counter()
    if args.from_logs:
        result = from_logs(args.logs, args.out, args.seed)
    else:
        result = mhd.run_pipeline(0 if args.seed is None else args.seed, log_dir=args.logs)
    mhd.save_artefact(result, args.out)
    if args.out == mhd.ARTEFACT_PATH:       # the shipped demonstrations: the task's data follows them
        mhd.save_task_data(result.paths)
    wall = time.perf_counter() - start
    logs_bytes = sum(f.stat().st_size for f in args.logs.glob("*.csv"))
    emit({"bench": "make_meat_hook_demos", "mode": "from_logs" if args.from_logs else "full", "seed": result.seed,
          "n_poses": result.settings.n_poses, **{k: round(v, 3) if isinstance(v, float) else v
                                                 for k, v in result.error().items()},
          "lengths": [len(q) for q in result.paths], "artefact_bytes": args.out.stat().st_size,
          "logs_bytes": logs_bytes, "wall_s": round(wall, 3)})
    return 0


if __name__ == "__main__":
    sys.exit(main())

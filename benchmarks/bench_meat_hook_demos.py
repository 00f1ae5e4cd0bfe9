"""The meat-hook expert pipeline (:mod:`irl_course.capstone.demonstrations`): the calibration error it leaves in
the demonstrations, and its wall time (JSON lines).

* ``calibration_error``, one line per calibration session size (chapter 09's 12 poses and the pipeline's 16):
  the true error of the final demonstrations, mean and max mm of the point-to-path distance from the simulated
  human's true path, over seeds 0..N-1 (mean over seeds, worst seed, how many meet the 3 mm target), and the
  calibration's own part (how far the estimated T_world_base moves the points, mm). Target (issue 16): mean
  within 3 mm at chapter 09's default noise (1.5 mm, 0.2 deg per axis).
* ``alignment``: how far the averaged ("expected") demonstration passes from each N = 2 viapoint (table edge,
  top of the hook), averaged by time index as the thesis did (clipped/padded to 75 samples, its Fig. 8.14
  problem), after arc-length alignment and after DTW alignment; for the human's raw, time-sampled paths and for
  the shipped 0.02 m-resampled demonstrations.
* ``shipped``: the same figures for the shipped artefact (its seed) and the pipeline's wall time (best of 3,
  stages 1-5 including writing and reading the CSV logs).

    python -m benchmarks meat_hook_demos
    python -m benchmarks.bench_meat_hook_demos --seeds 40      # more seeds
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from benchmarks._common import emit
from irl_course.capstone import demonstrations as mhd


def error_over_seeds(n_poses: int, n_seeds: int) -> dict:
    settings = mhd.with_settings(n_poses=n_poses)
    errors = [mhd.run_pipeline(seed, settings).error() for seed in range(n_seeds)]
    mean = np.array([e["mean_mm"] for e in errors])
    worst = np.array([e["max_mm"] for e in errors])
    shift = np.array([e["calibration_shift_mean_mm"] for e in errors])
    return {"bench": "meat_hook_demos", "case": "calibration_error", "n_poses": n_poses, "seeds": n_seeds,
            "mean_mm": round(float(mean.mean()), 3), "mean_mm_std": round(float(mean.std()), 3),
            "mean_mm_worst_seed": round(float(mean.max()), 3), "max_mm": round(float(worst.mean()), 3),
            "max_mm_worst_seed": round(float(worst.max()), 3),
            "calibration_shift_mean_mm": round(float(shift.mean()), 3),
            "target_mean_mm": mhd.ERROR_TARGET_MM, "seeds_meeting_target": int(np.sum(mean <= mhd.ERROR_TARGET_MM)),
            "default": n_poses == mhd.PipelineSettings().n_poses}


def alignment(shipped) -> list[dict]:
    from irl_course.robot import trajectory_metrics as tm
    from irl_course.robot.envs.meat_hook_task import viapoint_set

    raw = [d.positions for d in mhd.ground_truth_demonstrations(shipped.settings,
                                                                 seed=mhd.stage_seeds(shipped.seed)["human"])]
    rows = []
    for name, demos in (("raw time-sampled", raw), ("shipped 0.02 m steps", shipped.paths)):
        row = {"bench": "meat_hook_demos", "case": "alignment", "demos": name,
               "lengths": [len(d) for d in demos]}
        for align in (None, "arclength", "dtw"):
            avg = tm.average_trajectory(demos, align=align, n_points=tm.THESIS_HORIZON)
            row[f"mm_to_v1_v2_{align or 'time_index'}"] = [round(1000 * tm.min_distance_to_point(avg, v), 1)
                                                           for v in viapoint_set(2)]
        rows.append(row)
    return rows


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(prog="python -m benchmarks.bench_meat_hook_demos")
    p.add_argument("--seeds", type=int, default=20, help="seeds per session size (default 20)")
    args = p.parse_args([] if argv is None else argv)
    for n_poses in (12, mhd.PipelineSettings().n_poses):
        emit(error_over_seeds(n_poses, args.seeds))
    shipped = mhd.load_artefact()
    for row in alignment(shipped):
        emit(row)
    best = float("inf")
    for _ in range(3):
        start = time.perf_counter()
        mhd.run_pipeline(shipped.seed, shipped.settings)
        best = min(best, time.perf_counter() - start)
    e = shipped.error()
    emit({"bench": "meat_hook_demos", "case": "shipped", "seed": shipped.seed, "n_poses": shipped.settings.n_poses,
          "mean_mm": round(e["mean_mm"], 3), "max_mm": round(e["max_mm"], 3), "p95_mm": round(e["p95_mm"], 3),
          "calibration_shift_mean_mm": round(e["calibration_shift_mean_mm"], 3),
          "T_world_base_error_mm": round(e["T_world_base_error_mm"], 3),
          "T_world_base_error_deg": round(e["T_world_base_error_deg"], 4),
          "target_mean_mm": mhd.ERROR_TARGET_MM, "meets_target": e["mean_mm"] <= mhd.ERROR_TARGET_MM,
          "pipeline_wall_s": round(best, 3), "artefact_bytes": mhd.ARTEFACT_PATH.stat().st_size})


if __name__ == "__main__":
    import sys

    main(sys.argv[1:])

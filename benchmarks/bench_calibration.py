"""Hand-eye calibration at scale: time and peak memory of :func:`irl_course.robot.calibration.calibrate`.

With ``pairs="all"`` a session of m poses makes m (m - 1) / 2 motion pairs, so time and memory grow with
m^2 (1,000 poses: 499,500 pairs). Before issue 21 ``tsai_lenz_rotation`` took a full SVD of the
(3P x 4) system, whose U alone is (3P)^2 numbers: 474 MB at 60 poses, and a failed 135 GiB allocation at
300. The thin SVD needs (3P x 4). A session logged at 30 Hz has thousands of poses: subsample it (every
k-th row, or poses with distinct orientations) to about 50-100, or use ``pairs="consecutive"`` (m - 1 pairs);
the last two lines show what each costs in accuracy.

    python -m benchmarks calibration
"""

from __future__ import annotations

import time
import tracemalloc
import warnings

import numpy as np

from benchmarks._common import emit
from irl_course.robot import calibration, se3, vive


def run(session, *, method: str = "tsai_lenz", pairs: str = "all", rows=slice(None)) -> dict:
    tracemalloc.start()
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", calibration.CalibrationWarning)
        cal = calibration.calibrate(session.T_base_tool[rows], session.T_world_tracker[rows], method=method,
                                    pairs=pairs)
    seconds = time.perf_counter() - start
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    t_err, r_err = se3.pose_errors(cal.X, session.X_true)
    return {"method": method, "pairs": pairs, "poses": cal.n_poses, "seconds": round(seconds, 3),
            "peak_mb": round(peak / 2**20, 1), "X_error_mm": round(1e3 * float(t_err), 3),
            "X_error_deg": round(float(np.degrees(r_err)), 4)}


def main() -> None:
    for n in (60, 300, 1000):
        session = vive.synthetic_session(n, seed=0)
        for method in ("tsai_lenz", "park_martin"):
            emit({"benchmark": "calibration", **run(session, method=method)})
    session = vive.synthetic_session(1000, seed=0)
    emit({"benchmark": "calibration", "case": "1000 poses, consecutive pairs", **run(session, pairs="consecutive")})
    emit({"benchmark": "calibration", "case": "1000 poses, every 10th", **run(session, rows=slice(None, None, 10))})


if __name__ == "__main__":
    main()

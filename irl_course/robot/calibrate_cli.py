"""``python -m irl_course calibrate POSES.csv TRACKER.csv``: hand-eye calibration from two logs (chapter 09).

POSES.csv holds the robot's tool poses T_base_tool, TRACKER.csv the VIVE tracker's poses T_world_tracker
as the VIVE reports them, both with the columns ``timestamp,x,y,z,qw,qx,qy,qz`` (s, m, unit quaternion),
row i of one file recorded at the same pose as row i of the other. Prints X = T_tool_tracker and
T_world_base with their residuals; ``-o result.json`` also writes them as JSON (atomically; never over an
input file). Exit status 2, with one line on stderr, for bad input, and when the residuals exceed
``--max-residual-deg`` / ``--max-residual-mm`` (a log with another quaternion order, or inverted poses).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import numpy as np

DESCRIPTION = """\
Hand-eye calibration of a VIVE tracker on a robot tool (thesis §6.2): solves A X = X B for
X = T_tool_tracker (tool <- tracker), then T_world_base (VIVE world <- robot base), with which
recorded points map into the robot base frame: p_base = inv(T_world_base) p_world (Eq. 6.1).
Both CSV files: timestamp,x,y,z,qw,qx,qy,qz (seconds, metres, unit quaternion), one row per pose,
row i of POSES (robot T_base_tool) taken at the same moment as row i of TRACKER (T_world_tracker).
A result whose residuals exceed the limits is refused (exit 2): quaternions stored x, y, z, w, inverted
poses or rows of different poses. Not detectable: POSES and TRACKER swapped (a consistent inverse problem).
Long logs (30 Hz): keep 50-100 poses (every k-th row of both files) or use --pairs consecutive."""


def build_parser() -> argparse.ArgumentParser:
    from irl_course.utils.cli import program_name

    p = argparse.ArgumentParser(prog=program_name("calibrate"), description=DESCRIPTION,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("poses", metavar="POSES.csv", help="robot tool poses T_base_tool")
    p.add_argument("tracker", metavar="TRACKER.csv", help="VIVE tracker poses T_world_tracker, as reported")
    p.add_argument("--method", choices=("tsai_lenz", "park_martin"), default="tsai_lenz",
                   help="the AX = XB solver (default: tsai_lenz, as in the thesis)")
    p.add_argument("--pairs", choices=("all", "consecutive"), default="all",
                   help="which pose pairs make motions: all i < j (default) or consecutive ones")
    p.add_argument("--rotation-noise-deg", type=float, default=None, metavar="DEG",
                   help="the tracker's per-axis orientation jitter, which sets how far the robot's and the tracker's "
                        "rotation angles may differ (default: 0.2, the VIVE figure)")
    p.add_argument("--max-residual-deg", type=float, default=None, metavar="DEG",
                   help="refuse a calibration whose rms tracker pose residual exceeds this (default: 8)")
    p.add_argument("--max-residual-mm", type=float, default=None, metavar="MM",
                   help="refuse a calibration whose rms tracker position residual exceeds this (default: 100)")
    p.add_argument("-o", "--output", metavar="RESULT.json", help="also write X, T_world_base and residuals as JSON")
    return p


def _check_output(output: str, *inputs: str) -> None:
    """Refuse, before any work, an output that is not .json, in a missing folder, or one of the inputs."""
    from irl_course.robot.calibration import CalibrationError
    from irl_course.utils.atomic import check_not_an_input

    path = Path(output)
    if path.suffix.lower() != ".json":
        raise CalibrationError(f"-o {output}: the result is written as JSON; give a path ending in .json")
    if not path.parent.is_dir():
        raise CalibrationError(f"-o {output}: the folder {str(path.parent)!r} does not exist")
    if path.is_dir():
        raise CalibrationError(f"-o {output}: is a folder")
    try:
        check_not_an_input(path, *inputs)
    except ValueError as exc:
        raise CalibrationError(f"-o {output}: {exc}") from None


def _matrix(name: str, T: np.ndarray) -> str:
    rows = "\n".join("  [" + ", ".join(f"{v: .6f}" for v in row) + "]" for row in T)
    return f"{name} =\n{rows}"


def main(argv: list[str] | None = None) -> int:
    """Run the calibration; 0 on success, 2 on bad input (the reason goes to stderr)."""
    from irl_course.robot import calibration, se3, vive
    from irl_course.utils.atomic import atomic_write

    args = build_parser().parse_args(argv)
    for stream in (sys.stdout, sys.stderr):  # a terminal that cannot show a path's character gets an escape, not a crash
        if hasattr(stream, "reconfigure"):
            stream.reconfigure(errors="backslashreplace")
    noise = calibration.DEFAULT_ROTATION_NOISE_DEG if args.rotation_noise_deg is None else args.rotation_noise_deg
    max_deg = calibration.DEFAULT_MAX_RESIDUAL_DEG if args.max_residual_deg is None else args.max_residual_deg
    max_mm = calibration.DEFAULT_MAX_RESIDUAL_MM if args.max_residual_mm is None else args.max_residual_mm
    try:
        for flag, value in (("--max-residual-deg", max_deg), ("--max-residual-mm", max_mm)):
            if not value > 0 or value == float("inf"):
                raise calibration.CalibrationError(f"{flag} must be a positive number, got {value}")
        if args.output:
            _check_output(args.output, args.poses, args.tracker)
        robot = vive.read_tracker_csv(args.poses)
        tracker = vive.read_tracker_csv(args.tracker)
        if len(robot.timestamps) != len(tracker.timestamps):
            raise calibration.CalibrationError(
                f"{args.poses} has {len(robot.timestamps)} poses but {args.tracker} has {len(tracker.timestamps)}; "
                "row i of each must be the same pose")
        result = calibration.calibrate(robot.poses, tracker.poses, method=args.method, pairs=args.pairs,
                                       rotation_noise_deg=noise)
        calibration.check_residuals(result.residuals, max_rotation_deg=max_deg, max_translation_mm=max_mm)
    except (vive.TrackerLogError, calibration.CalibrationError) as exc:
        print(f"calibrate: error: {exc}", file=sys.stderr)
        return 2
    summary = result.residuals.summary()
    print(f"hand-eye calibration ({result.method}, {result.n_poses} poses)")
    print(_matrix("X = T_tool_tracker", result.X))
    print(_matrix("T_world_base", result.T_world_base))
    print(result.residuals)
    if args.output:
        xyz_x, q_x = se3.pose_to_xyz_quat(result.X)
        xyz_b, q_b = se3.pose_to_xyz_quat(result.T_world_base)
        doc = {
            "method": result.method,
            "n_poses": result.n_poses,
            "convention": "T_a_b maps points from frame b into frame a; metres; quaternion (w, x, y, z)",
            "X_T_tool_tracker": {"matrix": result.X.tolist(), "xyz": xyz_x.tolist(), "quat_wxyz": q_x.tolist()},
            "T_world_base": {"matrix": result.T_world_base.tolist(), "xyz": xyz_b.tolist(), "quat_wxyz": q_b.tolist()},
            "residuals": summary,
        }
        try:
            with atomic_write(args.output, "w", encoding="utf-8") as f:
                json.dump(doc, f, indent=2)
        except OSError as exc:
            print(f"calibrate: error: cannot write {args.output}: {os.strerror(exc.errno) if exc.errno else exc}",
                  file=sys.stderr)
            return 2
        print(f"written to {args.output}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

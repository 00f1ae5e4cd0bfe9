"""The meat-hook expert demonstrations, end to end: simulated human, VIVE logs, calibration, base frame.

The thesis recorded 10 human demonstrations of hanging a piece of meat on a hook with a VIVE tracker on the
meat (thesis §6.1, §6.3, Fig. 6.7), calibrated the VIVE against the UR5 by a hand-eye calibration solved
with Tsai-Lenz (§6.2, Eq. 6.2-6.8), and mapped every recorded point into the robot base frame by Eq. 6.1,

    T_base_point = (T_world_base)^-1 T_world_point.

Its learning experiments (§8.2) then used those points as the expert's TCP path. This module repeats that
pipeline with a simulated human and a simulated VIVE, so every stage can be rerun from a seed and the error
the calibration leaves in the demonstrations is a true error, measured against the path the simulated
human really took. Each stage is one small function:

1. :func:`ground_truth_demonstrations` - 10 table-edge-to-hook motions in the robot base frame, the hook
   approached from above (the meat is lowered onto the tip): :func:`irl_course.robot.vive.expert_trajectories`
   with ``approach_m``;
2. :func:`record_demonstrations` / :func:`calibration_session` / :func:`write_logs` - what the VIVE logs for
   them in its own world frame (jitter, and dropouts where the tracker faces away from the lighthouses), and
   a calibration session of robot and tracker poses, written as chapter 09's CSV logs;
3. :func:`calibrate_from_logs` - the calibration read back from its logs and solved with Tsai-Lenz, giving
   the estimated T_world_base (Eq. 6.5);
4. :func:`map_to_base` - the demonstration logs read back and mapped into the base frame by Eq. 6.1 with
   that estimate;
5. :func:`trim_dwells` and :func:`resample` - the moments the hand holds still at either end (where the
   tracker's jitter would otherwise count as motion) merged into one point, then the path resampled by arc
   length to equal steps of at most 0.02 m, the env's action bound (thesis Table 8.2: actions in
   [-0.02, 0.02]^3 m).

:func:`run_pipeline` chains them; :func:`demonstrations_from_logs` is stages 3-5 alone, what one would run
on real logs. The result ships as ``irl_course/data/meat_hook_demos.npz`` (read by
:func:`load_demonstrations` and :func:`load_artefact`, without pickle) with the raw logs beside it in
``irl_course/data/meat_hook_logs/`` and what the task takes from them (the human starts and the N = 100
viapoints) in ``irl_course/data/meat_hook_task.json`` (:func:`save_task_data`); ``python -m benchmarks.make_meat_hook_demos`` regenerates both
(``--from-logs`` reruns stages 3-5 on the shipped logs).

Frames and units: metres everywhere; ``T_a_b`` maps points from frame b into frame a
(:mod:`irl_course.robot.se3`). The point recorded is the tracker's origin, which sits on the meat where it
hangs from the hook (§6.1). Chapter 09's model has no further tracker-to-point offset; :func:`map_to_base`
takes one (``T_tracker_point``) for real data where the tracker is mounted away from the hanging point.

How many calibration poses. The pipeline calibrates from 16 poses (``PipelineSettings.n_poses``): over seeds of
this pipeline at chapter 09's default noise, 16 was the smallest session whose demonstrations stayed within
:data:`ERROR_TARGET_MM` of the true paths on every seed; below that the mean error and its worst seed grow, and
the floor is the tracker's own jitter. ``python -m benchmarks meat_hook_demos`` measures it (12 and 16 poses);
the benchmarks page shows the recorded runs. Stage 5a (merging the dwells) is what makes the last steps of every
demonstration go down onto the hook.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from dataclasses import asdict, dataclass, field, replace
from functools import lru_cache
from pathlib import Path

import numpy as np

from irl_course.robot import calibration, se3, vive
from irl_course.robot import trajectory_metrics as tm
from irl_course.robot.envs.meat_hook_task import TASK_DATA_PATH, check_steps, task_data_from

DATA_DIR = Path(__file__).resolve().parents[1] / "data"
ARTEFACT_PATH = DATA_DIR / "meat_hook_demos.npz"
LOG_DIR = DATA_DIR / "meat_hook_logs"
FORMAT_VERSION = 1
STEP_M = 0.02                    # the env's action bound per axis (thesis Table 8.2)
ERROR_TARGET_MM = 3.0            # the largest mean distance from the true path allowed at chapter 09's default noise
ROBOT_LOG = "calibration_robot.csv"      # T_base_tool of the calibration poses, as the robot reports them
TRACKER_LOG = "calibration_tracker.csv"  # T_world_tracker at the same poses, as the VIVE reports them


def demo_log_name(i: int) -> str:
    """File name of demonstration i's tracker log (T_world_tracker over time)."""
    return f"demo_{i:02d}.csv"


class DemoArtefactError(ValueError):
    """A demonstrations file that cannot be trusted; the message names the file and what is wrong."""


@dataclass(frozen=True)
class PipelineSettings:
    """Everything the pipeline's result depends on, besides the seed (stored in the artefact as JSON)."""

    n_demos: int = 10                 # thesis Fig. 6.7
    n_poses: int = 16                 # calibration poses, chosen by measurement (module docstring)
    position_sigma_m: float = 0.0015  # tracker jitter per axis: chapter 09's ViveTracker default
    rotation_sigma_deg: float = 0.2   # idem, orientation
    approach_m: float = 0.05          # the last part: straight down onto the hook tip from this height
    goal_sigma_m: float = 0.003       # where the meat ends up hanging, per axis, around the hook tip
    start_sigma_m: float = 0.015      # where the piece is picked up on the table edge (chapter 09's default)
    rate_hz: float = 30.0             # tracker samples per second
    dwell_radius_m: float = 0.01      # stage 5: samples this close to an end point count as holding still
    step_m: float = STEP_M            # stage 5: the resampling step along the path
    method: str = "tsai_lenz"         # the AX = XB solver (thesis §6.2)

    def tracker(self) -> vive.ViveTracker:
        """The simulated tracker: chapter 09's noise model with these jitter figures."""
        return vive.ViveTracker(position_sigma_m=self.position_sigma_m, rotation_sigma_deg=self.rotation_sigma_deg)

    def to_json(self) -> str:
        return json.dumps(asdict(self), sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> "PipelineSettings":
        data = json.loads(text)
        known = set(cls.__dataclass_fields__)
        if not isinstance(data, dict) or not set(data) <= known:
            raise ValueError(f"pipeline settings should be a JSON object with keys from {sorted(known)}")
        return cls(**data)


def stage_seeds(seed: int) -> dict[str, int]:
    """Independent seeds for the three random stages, derived from one seed (numpy's SeedSequence)."""
    human, tracker, session = np.random.SeedSequence(int(seed)).generate_state(3)
    return {"human": int(human), "tracker": int(tracker), "session": int(session)}


# -- stage 1: the human, in the robot base frame --------------------------------------------------
def ground_truth_demonstrations(settings: PipelineSettings | None = None, *, seed: int = 0) -> list[vive.ExpertTrajectory]:
    """Stage 1: ``settings.n_demos`` human demonstrations from the table edge to the hook (thesis Fig. 6.7),
    robot base frame, metres: starts spread around ``vive.EXPERT_START``, different speeds and paths,
    ending on ``vive.EXPERT_GOAL`` after a straight descent of ``approach_m`` (hung from above)."""
    s = settings or PipelineSettings()
    return vive.expert_trajectories(s.n_demos, seed=seed, rate_hz=s.rate_hz, start_sigma_m=s.start_sigma_m,
                                    goal_sigma_m=s.goal_sigma_m, approach_m=s.approach_m)


# -- stage 2: what the VIVE logs ------------------------------------------------------------------
def record_demonstrations(demos, settings: PipelineSettings | None = None, *, seed: int = 0,
                          T_world_base=vive.DEFAULT_T_WORLD_BASE) -> list[tuple[np.ndarray, np.ndarray]]:
    """Stage 2a: the tracker readings of each demonstration in the VIVE world frame, with noise and
    dropouts: [(timestamps (m,), T_world_tracker (m, 4, 4))] (:func:`irl_course.robot.vive.record_expert`)."""
    s = settings or PipelineSettings()
    return vive.record_expert(demos, T_world_base, seed=seed, tracker=s.tracker())


def calibration_session(settings: PipelineSettings | None = None, *, seed: int = 0,
                        T_world_base=vive.DEFAULT_T_WORLD_BASE) -> vive.CalibrationSession:
    """Stage 2b: a calibration session of ``n_poses`` robot poses with the tracker on the tool (thesis
    Fig. 6.5-6.6) and the VIVE's readings of them (:func:`irl_course.robot.vive.synthetic_session`)."""
    s = settings or PipelineSettings()
    return vive.synthetic_session(s.n_poses, seed=seed, tracker=s.tracker(), T_world_base_true=T_world_base)


def write_logs(log_dir, demo_logs, session: vive.CalibrationSession) -> list[Path]:
    """Stage 2c: the logs as chapter 09's CSV files (``timestamp,x,y,z,qw,qx,qy,qz``) in ``log_dir``:
    ``demo_00.csv`` ... (VIVE world frame), ``calibration_robot.csv`` (T_base_tool) and
    ``calibration_tracker.csv`` (T_world_tracker), one row per calibration pose, 2 s apart.

    Each file is written to a temporary name and renamed into place (never half-written); logs of
    demonstrations beyond ``len(demo_logs)`` left from an earlier run are removed."""
    log_dir = Path(log_dir)
    log_dir.mkdir(parents=True, exist_ok=True)
    visible = session.visible
    t_cal = 2.0 * np.arange(int(visible.sum()))
    files = [(ROBOT_LOG, t_cal, session.T_base_tool[visible]), (TRACKER_LOG, t_cal, session.T_world_tracker[visible])]
    files += [(demo_log_name(i), t, T) for i, (t, T) in enumerate(demo_logs)]
    written = []
    for name, t, T in files:
        fd, tmp = tempfile.mkstemp(dir=log_dir, prefix=f".{name}.", suffix=".tmp")
        os.close(fd)
        try:
            vive.write_tracker_csv(tmp, t, T)
            os.chmod(tmp, 0o644)                        # mkstemp makes it private; a log is for reading
            os.replace(tmp, log_dir / name)
        finally:
            if os.path.exists(tmp):
                os.remove(tmp)
        written.append(log_dir / name)
    for stale in log_dir.glob("demo_*.csv"):
        if stale not in written:
            stale.unlink()
    return written


# -- stage 3: the calibration ------------------------------------------------------------------------
def calibrate_from_logs(log_dir, *, method: str = "tsai_lenz",
                        rotation_noise_deg: float = calibration.DEFAULT_ROTATION_NOISE_DEG) -> calibration.Calibration:
    """Stage 3: read the calibration logs back and solve AX = XB (Tsai-Lenz by default, thesis Eq. 6.2-6.8);
    the result carries the estimated T_world_base (Eq. 6.5, rotations by their chordal mean).

    ``rotation_noise_deg`` is the tracker's declared orientation jitter per axis: the consistency check of
    :func:`irl_course.robot.calibration.calibrate` warns and refuses at multiples of it."""
    log_dir = Path(log_dir)
    robot = vive.read_tracker_csv(log_dir / ROBOT_LOG)
    tracker = vive.read_tracker_csv(log_dir / TRACKER_LOG)
    if len(robot.timestamps) != len(tracker.timestamps):
        raise calibration.CalibrationError(
            f"{log_dir / ROBOT_LOG} has {len(robot.timestamps)} poses but {log_dir / TRACKER_LOG} has "
            f"{len(tracker.timestamps)}; row i of each must be the same pose")
    return calibration.calibrate(robot.poses, tracker.poses, method=method, rotation_noise_deg=rotation_noise_deg)


# -- stage 4: into the robot base frame (Eq. 6.1) -------------------------------------------------------
def map_to_base(log: vive.TrackerLog, T_world_base, *, T_tracker_point=None) -> np.ndarray:
    """Stage 4: the recorded points (m, 3) in the robot base frame, metres, by thesis Eq. 6.1:

        T_base_point_k = T_world_base^-1 T_world_tracker_k T_tracker_point.

    ``T_tracker_point`` (4, 4) is where the point of interest sits in the tracker's frame; the default
    (None, the identity) records the tracker's own origin, as chapter 09 and the thesis do."""
    poses = calibration.to_base(log.poses, T_world_base)                          # Eq. 6.1
    if T_tracker_point is not None:
        poses = poses @ se3.check_transforms(T_tracker_point, name="T_tracker_point")
    return se3.translation(poses).copy()


# -- stage 5: dwells and resampling ---------------------------------------------------------------------
def trim_dwells(path, radius_m: float = 0.01) -> np.ndarray:
    """Stage 5a: merge the samples at each end of ``path`` (m, 3) that lie within ``radius_m`` of that end
    point into one point, their mean.

    A hand that holds still (the meat lying on the table, then hanging on the hook) still gives a new,
    jittered reading every frame, and the jitter adds up as distance travelled: resampled by arc length,
    a second at rest becomes a zig-zag of steps in random directions, right where the env tests that the
    last steps go down onto the hook. The mean of the resting samples is also a better estimate of where
    the hand rested than any one of them. Samples in the middle of the path are kept as they are."""
    p = np.asarray(path, dtype=float)
    if len(p) < 3:
        return p.copy()
    near_start = np.linalg.norm(p - p[0], axis=1) <= radius_m
    near_end = np.linalg.norm(p - p[-1], axis=1) <= radius_m
    first = int(np.argmin(near_start)) if not near_start.all() else len(p)     # first sample off the start
    last = len(p) - 1 - int(np.argmin(near_end[::-1])) if not near_end.all() else -1   # last one off the end
    if first > last:                                    # the whole path is one dwell (or the two overlap)
        return p.mean(axis=0, keepdims=True)
    return np.concatenate([p[:first].mean(axis=0, keepdims=True), p[first:last + 1],
                           p[last + 1:].mean(axis=0, keepdims=True)])


def resample(path, step_m: float = STEP_M) -> np.ndarray:
    """Stage 5b: ``path`` (m, 3) resampled to equal steps along its length, the fewest that are no longer
    than ``step_m`` (so just under ``step_m`` unless it divides the length), so consecutive points differ
    by at most one action of the env (:func:`irl_course.robot.trajectory_metrics.resample_by_arclength`)."""
    return np.asarray(tm.resample_by_arclength(np.asarray(path, dtype=float), step_m), dtype=np.float64)


def demonstrations_from_logs(log_dir, settings: PipelineSettings | None = None) -> tuple[list[np.ndarray], calibration.Calibration]:
    """Stages 3-5 on the logs in ``log_dir``: (the demonstrations, each (T_i, 3) in the base frame, metres,
    in equal steps of at most ``step_m``; the calibration they were mapped with). What one would run on
    real VIVE logs."""
    s = settings or PipelineSettings()
    log_dir = Path(log_dir)
    cal = calibrate_from_logs(log_dir, method=s.method, rotation_noise_deg=s.rotation_sigma_deg)
    files = sorted(log_dir.glob("demo_*.csv"))
    if not files:
        raise FileNotFoundError(f"{log_dir}: no demonstration logs (demo_00.csv, ...)")
    paths = []
    for f in files:
        points = map_to_base(vive.read_tracker_csv(f), cal.T_world_base)
        paths.append(resample(trim_dwells(points, s.dwell_radius_m), s.step_m))
    return paths, cal


# -- the true error ---------------------------------------------------------------------------------------
def point_to_path_distance(points, path) -> np.ndarray:
    """Distance (m) of each point (n, 3) to the polyline ``path`` (m, 3), to its nearest segment: shape (n,)
    (:func:`irl_course.robot.trajectory_metrics.distances_to_path`, arguments in the order of this module)."""
    return tm.distances_to_path(path, points)


def demonstration_error(paths, ground_truth) -> dict:
    """The true error in the demonstrations: for every point of every path, its distance to the true path
    of the same demonstration (point-to-path, so a point moved along the path costs nothing, as it
    should for a path that the env replays step by step). Returns mean, max and 95th percentile in mm."""
    if len(paths) != len(ground_truth):
        raise ValueError(f"{len(paths)} demonstrations but {len(ground_truth)} ground-truth paths")
    d = np.concatenate([point_to_path_distance(p, g) for p, g in zip(paths, ground_truth)])
    return {"mean_mm": float(1e3 * d.mean()), "max_mm": float(1e3 * d.max()),
            "p95_mm": float(1e3 * np.percentile(d, 95)), "points": int(d.size)}


# -- the whole pipeline ---------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class MeatHookDemos:
    """The pipeline's result, as stored in the artefact.

    ``paths``: the demonstrations, each (T_i, 3), base frame, metres, in equal steps of at most
    ``settings.step_m``; ``ground_truth``: the simulated human's true paths, each (m_i, 3), base frame,
    at ``settings.rate_hz``;
    ``T_world_base``: the calibration's estimate; ``T_world_base_true``, ``X``, ``X_true``: the estimated
    and true tracker mounting T_tool_tracker of the calibration session, for the record."""

    paths: list
    ground_truth: list
    T_world_base: np.ndarray
    T_world_base_true: np.ndarray
    X: np.ndarray
    X_true: np.ndarray
    seed: int
    settings: PipelineSettings = field(default_factory=PipelineSettings)

    def error(self) -> dict:
        """:func:`demonstration_error` of the paths, plus the calibration's own error: how far the
        estimated T_world_base moves the mapped points from where the true one puts them (mm), and
        its translation (mm) and rotation (deg) error."""
        out = demonstration_error(self.paths, self.ground_truth)
        shift = np.concatenate([np.linalg.norm(calibration.to_base(se3.transform_points(self.T_world_base_true, g),
                                                                   self.T_world_base) - g, axis=1)
                                for g in self.ground_truth])
        dt, dr = se3.pose_errors(self.T_world_base, self.T_world_base_true)
        out.update(calibration_shift_mean_mm=float(1e3 * shift.mean()), calibration_shift_max_mm=float(1e3 * shift.max()),
                   T_world_base_error_mm=float(1e3 * dt), T_world_base_error_deg=float(np.degrees(dr)))
        return out


def run_pipeline(seed: int = 0, settings: PipelineSettings | None = None, *, log_dir=None) -> MeatHookDemos:
    """Stages 1-5 from one seed: simulate, write the CSV logs, then calibrate, map and resample from the
    logs as read back, and check the result (:func:`validate_demonstrations`).

    The logs are written to a temporary folder (beside ``log_dir`` when one is given) and moved into
    ``log_dir``, one rename per file, only once the demonstrations made from them pass the check: a run
    that fails, or is interrupted before then, leaves the logs already in ``log_dir`` as they were."""
    s = settings or PipelineSettings()
    seeds = stage_seeds(seed)
    demos = ground_truth_demonstrations(s, seed=seeds["human"])                       # 1
    logs = record_demonstrations(demos, s, seed=seeds["tracker"])                      # 2
    session = calibration_session(s, seed=seeds["session"])
    parent = None
    if log_dir is not None:
        log_dir = Path(log_dir)
        parent = log_dir.parent                    # beside log_dir: moving the files in is then a rename
        parent.mkdir(parents=True, exist_ok=True)
    tmp = tempfile.mkdtemp(prefix=".meat_hook_logs.", suffix=".tmp", dir=parent)
    try:
        written = write_logs(tmp, logs, session)
        paths, cal = demonstrations_from_logs(tmp, s)                                  # 3-5
        validate_demonstrations(paths, step_m=s.step_m)
        if log_dir is not None:
            _install_logs(written, log_dir)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return MeatHookDemos(paths, [d.positions.copy() for d in demos], cal.T_world_base, session.T_world_base_true,
                         cal.X, session.X_true, int(seed), s)


def _install_logs(files: list[Path], log_dir: Path) -> None:
    """Move the log ``files`` into ``log_dir`` one rename at a time (each replaces its old version whole),
    then remove demonstration logs there that the new set does not have. Other files are left alone."""
    log_dir.mkdir(parents=True, exist_ok=True)
    names = {f.name for f in files}
    for f in files:
        os.replace(f, log_dir / f.name)
    for stale in log_dir.glob("demo_*.csv"):
        if stale.name not in names:
            stale.unlink()


# -- checks: base frame, metres ---------------------------------------------------------------------------
def validate_demonstrations(paths, *, start=vive.EXPERT_START, goal=vive.EXPERT_GOAL, start_tol_m: float = 0.06,
                            goal_tol_m: float = 0.03, step_m: float = STEP_M) -> list[np.ndarray]:
    """Check that ``paths`` are table-edge-to-hook demonstrations in the robot base frame, in metres, and
    resampled to ``step_m``; return them as float64 arrays. Raises ``ValueError`` naming what is wrong:

    * not a non-empty list of (T, 3) arrays with T >= 2, or NaN / inf;
    * steps whose median is far from ``step_m`` (millimetres give steps of ~20, a path not resampled
      steps of any size), or a step longer than ``step_m``;
    * a start farther than ``start_tol_m`` from the table edge ``start`` or an end farther than
      ``goal_tol_m`` from the hook ``goal`` (not the base frame: the VIVE's world frame, say).
    """
    if isinstance(paths, np.ndarray):
        paths = [paths] if paths.ndim == 2 else list(paths)
    paths = list(paths)
    if not paths:
        raise ValueError("no demonstrations given")
    start, goal = np.asarray(start, dtype=float), np.asarray(goal, dtype=float)
    T_base_world = se3.inverse(vive.DEFAULT_T_WORLD_BASE)
    out = []
    for i, path in enumerate(paths):
        p = np.asarray(path, dtype=np.float64)
        if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 2:
            raise ValueError(f"demonstration {i}: expected a (T, 3) array of positions with T >= 2, got shape {p.shape}")
        if not np.all(np.isfinite(p)):
            raise ValueError(f"demonstration {i}: contains NaN or infinite values")
        steps = np.linalg.norm(np.diff(p, axis=0), axis=1)
        median = float(np.median(steps))
        if median > 10 * step_m and np.max(np.abs(p)) > 10.0:
            raise ValueError(f"demonstration {i}: median step {median:.4g} and coordinates up to {np.max(np.abs(p)):.4g}: "
                             f"the path looks like millimetres; expected metres ({step_m} m steps)")
        if median < 0.5 * step_m:
            raise ValueError(f"demonstration {i}: steps should be {step_m} m along the path (resampled by arc length), "
                             f"got a median of {median:.4g}; not resampled (meat_hook_demos.resample)?")
        check_steps(p, i, step_m)
        d_start, d_goal = np.linalg.norm(p[0] - start), np.linalg.norm(p[-1] - goal)
        if d_start > start_tol_m or d_goal > goal_tol_m:
            hint = ""
            if np.linalg.norm(se3.transform_points(T_base_world, p[0]) - start) <= start_tol_m:
                hint = " It looks like the VIVE world frame: map it with Eq. 6.1, p_base = T_world_base^-1 p_world."
            raise ValueError(f"demonstration {i}: not in the robot base frame? It starts {d_start:.3f} m from the table "
                             f"edge {np.round(start, 4).tolist()} (tolerance {start_tol_m} m) and ends {d_goal:.3f} m "
                             f"from the hook {np.round(goal, 4).tolist()} (tolerance {goal_tol_m} m).{hint}")
        out.append(p)
    return out


# -- the artefact -----------------------------------------------------------------------------------------
def _flat(paths) -> tuple[np.ndarray, np.ndarray]:
    offsets = np.concatenate([[0], np.cumsum([len(p) for p in paths])]).astype(np.int64)
    return np.concatenate([np.asarray(p, dtype=np.float64) for p in paths]), offsets


def save_artefact(result: MeatHookDemos, path=ARTEFACT_PATH) -> Path:
    """Write ``result`` as a compressed ``.npz`` of plain arrays (ragged paths as a flat (N, 3) array plus
    offsets (E + 1,)), atomically: to a temporary file beside ``path``, then renamed onto it."""
    path = Path(path)
    paths_flat, paths_offsets = _flat(result.paths)
    truth_flat, truth_offsets = _flat(result.ground_truth)
    error = result.error()
    arrays = {
        "format_version": np.int64(FORMAT_VERSION), "units": np.str_("m"), "frame": np.str_("robot base"),
        "paths_flat": paths_flat, "paths_offsets": paths_offsets,
        "ground_truth_flat": truth_flat, "ground_truth_offsets": truth_offsets,
        "T_world_base_estimated": np.asarray(result.T_world_base, dtype=np.float64),
        "T_world_base_true": np.asarray(result.T_world_base_true, dtype=np.float64),
        "X_estimated": np.asarray(result.X, dtype=np.float64), "X_true": np.asarray(result.X_true, dtype=np.float64),
        "seed": np.int64(result.seed), "settings_json": np.str_(result.settings.to_json()),
        "error_json": np.str_(json.dumps(error, sort_keys=True)),
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez_compressed(f, **arrays)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return path


_KEYS = ("format_version", "units", "frame", "paths_flat", "paths_offsets", "ground_truth_flat",
         "ground_truth_offsets", "T_world_base_estimated", "T_world_base_true", "X_estimated", "X_true",
         "seed", "settings_json")


def _split(flat, offsets, name: str, where: str) -> list[np.ndarray]:
    if flat.ndim != 2 or flat.shape[1] != 3 or flat.dtype != np.float64:
        raise DemoArtefactError(f"{where}: {name}_flat should be a float64 (N, 3) array, got {flat.dtype} {flat.shape}")
    if (offsets.ndim != 1 or offsets.dtype.kind not in "iu" or len(offsets) < 2 or offsets[0] != 0
            or offsets[-1] != len(flat) or np.any(np.diff(offsets) < 2)):
        raise DemoArtefactError(f"{where}: {name}_offsets should run from 0 to {len(flat)} in steps of at least 2 "
                                f"(one entry per path, plus one), got {offsets.tolist()[:12]}")
    return [flat[a:b].copy() for a, b in zip(offsets[:-1], offsets[1:])]


def load_artefact(path=ARTEFACT_PATH) -> MeatHookDemos:
    """Read and check a demonstrations file written by :func:`save_artefact` (no pickle). Raises
    :class:`DemoArtefactError` naming the file and the problem: missing, not an npz, a missing key, a wrong
    shape or dtype, offsets that do not split the paths, not rigid transforms, or paths that fail
    :func:`validate_demonstrations` (the wrong frame or units)."""
    path = Path(path)
    where = str(path)
    if not path.is_file():
        raise DemoArtefactError(f"{where}: no such file; regenerate it with python -m benchmarks.make_meat_hook_demos")
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except DemoArtefactError:
        raise
    except Exception as exc:  # a truncated file, not a zip, an object array (pickle) ...
        raise DemoArtefactError(f"{where}: cannot be read as a plain .npz ({type(exc).__name__}: {exc})") from None
    missing = [k for k in _KEYS if k not in data]
    if missing:
        raise DemoArtefactError(f"{where}: missing {missing}; is this a meat-hook demonstrations file?")
    if int(data["format_version"]) != FORMAT_VERSION:
        raise DemoArtefactError(f"{where}: format_version {int(data['format_version'])}, expected {FORMAT_VERSION}")
    if str(data["units"]) != "m" or str(data["frame"]) != "robot base":
        raise DemoArtefactError(f"{where}: units {str(data['units'])!r} and frame {str(data['frame'])!r}; "
                                "expected 'm' and 'robot base'")
    paths = _split(data["paths_flat"], data["paths_offsets"], "paths", where)
    truth = _split(data["ground_truth_flat"], data["ground_truth_offsets"], "ground_truth", where)
    if len(paths) != len(truth):
        raise DemoArtefactError(f"{where}: {len(paths)} paths but {len(truth)} ground-truth paths")
    transforms = {}
    for key in ("T_world_base_estimated", "T_world_base_true", "X_estimated", "X_true"):
        try:
            transforms[key] = se3.check_transforms(data[key], name=key)
        except se3.SE3Error as exc:
            raise DemoArtefactError(f"{where}: {exc}") from None
        if transforms[key].shape != (4, 4):
            raise DemoArtefactError(f"{where}: {key} should be one (4, 4) transform, got shape {transforms[key].shape}")
    try:
        settings = PipelineSettings.from_json(str(data["settings_json"]))
        paths = validate_demonstrations(paths, step_m=settings.step_m)
    except (ValueError, TypeError) as exc:
        raise DemoArtefactError(f"{where}: {exc}") from None
    return MeatHookDemos(paths, truth, transforms["T_world_base_estimated"], transforms["T_world_base_true"],
                         transforms["X_estimated"], transforms["X_true"], int(data["seed"]), settings)


def load_demonstrations(path=ARTEFACT_PATH) -> list[np.ndarray]:
    """The shipped meat-hook demonstrations: a list of ``n_demos`` float64 arrays (T_i, 3), robot base
    frame, metres, in equal steps of at most 0.02 m, from near the table edge to the hook tip (from above)."""
    return load_artefact(path).paths


def with_settings(**changes) -> PipelineSettings:
    """The default settings with some fields changed, e.g. ``with_settings(n_poses=12)``."""
    return replace(PipelineSettings(), **changes)


# -- what the rest of the course reads ---------------------------------------------------------------------
@lru_cache(maxsize=1)
def _expert_paths() -> tuple[np.ndarray, ...]:
    out = []
    for p in load_demonstrations():
        p = np.array(p, dtype=float)
        p.setflags(write=False)
        out.append(p)
    return tuple(out)


def expert_paths() -> list[np.ndarray]:
    """The 10 shipped expert demonstrations (simulated human, VIVE, Tsai-Lenz calibration, Eq. 6.1): (T_i, 3)
    paths in the base frame, 0.02 m apart, read-only arrays."""
    return list(_expert_paths())


def save_task_data(paths, path=TASK_DATA_PATH) -> Path:
    """Write what the meat-hook task takes from the demonstrations (the human starts, the N = 100 viapoints)
    to ``meat_hook_task.json``, atomically (a temporary file beside it, then a rename)."""
    path = Path(path)
    text = json.dumps({"units": "m", "frame": "robot base", **task_data_from(paths)}, indent=1) + "\n"
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return path

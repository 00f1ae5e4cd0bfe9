"""A simulated HTC VIVE tracker, synthetic calibration sessions, a synthetic human expert, and tracker logs.

The thesis records expert demonstrations with a VIVE tracker and relates them to the UR5 by a hand-eye
calibration (thesis §6.1-6.3). This module makes the same data with a known ground truth, so that the
errors of a calibration are true errors, not residuals:

* :class:`ViveTracker` — measurement noise. Default jitter 1.5 mm (per axis, standard deviation) and
  0.2 deg (per axis, a small random rotation); occlusion: a tracker that faces no lighthouse is lost
  (a dropout, NaN), one that is only partly visible is noisier and sometimes jumps (an outlier), as the
  thesis observed (§6.3: noisy measurements "when the tracker was not visible or only partly visible").
* :func:`synthetic_session` — n robot poses in a UR5 workspace with diverse tool orientations, and the
  tracker poses the VIVE would report, for a ground-truth X = T_tool_tracker and T_world_base.
* :func:`expert_trajectories` — smooth table-edge-to-hook motions with human-like variation of start,
  speed and path (thesis Fig. 6.2, 6.7), in the robot base frame; :func:`record_expert` turns them into
  what the VIVE would log in its world frame.
* :func:`read_tracker_csv` / :func:`write_tracker_csv` — logs with columns
  ``timestamp, x, y, z, qw, qx, qy, qz`` (seconds, metres, unit quaternion), validated on reading.

About the noise figures. Published studies of the VIVE agree on the pattern and differ on the numbers:

* Niehorster, Li & Lappe (2017), "The accuracy and precision of position and orientation tracking in the
  HTC Vive virtual reality system for scientific research", i-Perception 8(3), doi:10.1177/2041669517708205:
  tracking precision is high and latency low (22 ms), but the reported frame is tilted against the
  physical floor, and the offset changes a lot whenever tracking is briefly lost.
* Bauer, Lienhart & Jost (2021), "Accuracy investigation of the pose determination of a VR system",
  Sensors 21(5), 1622, doi:10.3390/s21051622 (HTC Vive Pro): position readings reproducible within a few
  millimetres, systematic errors of several centimetres, a tilt of about 0.4 deg of the reference plane.
* Sansone et al. (2021), "Robustness and static-positional accuracy of the SteamVR 1.0 virtual reality
  tracking system", Virtual Reality, doi:10.1007/s10055-021-00584-5: static accuracy 0.5 +- 0.2 cm in the
  floor plane and 1.7 +- 1.2 cm vertically, a tilted surface, and an offset that differs per acquisition.

The default jitter of 1.5 mm per axis sits inside Bauer et al.'s "few millimetres" of reproducibility and
stands for a tracker moved by a robot between poses. The 0.2 deg of orientation jitter is this course's
choice (none of the studies above gives an orientation-jitter figure we could check). Change both with
``ViveTracker(position_sigma_m=..., rotation_sigma_deg=...)``. The frame tilt of those studies is part of
the ground-truth T_world_base here (a calibration absorbs it); offset jumps after tracking loss are not
modelled (they would need a recalibration, which is the studies' point).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from irl_course.robot import se3
from irl_course.utils.atomic import atomic_write

# The nominal task in the robot base frame, metres (thesis §6.3, Fig. 6.7): table edge -> hook.
EXPERT_START = np.array([0.0313, 0.7865, 0.0830])
EXPERT_GOAL = np.array([-0.6830, 0.0109, 0.3352])

UR5_REACH_M = 0.85          # UR5 reach from the base axis (UR5 data sheet)
CSV_COLUMNS = ("timestamp", "x", "y", "z", "qw", "qx", "qy", "qz")


def _rot(axis: str, angle: float) -> np.ndarray:
    return se3.axis_angle_to_matrix(angle * np.eye(3)["xyz".index(axis)])


# Ground truth used unless a session is given its own. The VIVE world is y-up (as SteamVR reports);
# the robot base is z-up, stands 0.8 m above the VIVE floor and is turned 120 deg; the VIVE frame is
# tilted by 0.4 deg (the size Bauer et al. 2021 measured).
DEFAULT_T_WORLD_BASE = se3.make_transform(
    _rot("z", np.radians(0.4)) @ _rot("x", -np.pi / 2) @ _rot("z", np.radians(120.0)), [1.10, 0.80, -0.60])
# The tracker sits 6 cm behind the flange, 3 cm off-axis, its z axis (the face with the light sensors)
# pointing back out of the tool (up when the tool points down), turned 30 deg about it.
DEFAULT_X = se3.make_transform(_rot("x", np.pi) @ _rot("z", np.radians(30.0)), [0.03, 0.0, -0.06])
# Two lighthouses, VIVE world frame (y up), in opposite upper corners of the room, metres.
DEFAULT_LIGHTHOUSES = np.array([[-0.6, 2.4, -2.0], [2.8, 2.4, 0.9]])


# -- the tracker ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ViveTracker:
    """Noise model of one VIVE tracker (see the module docstring for the figures' sources).

    ``visibility`` of a pose is the best cosine between the tracker's sensor face (its z axis) and the
    direction to a lighthouse: 1 facing one squarely, <= 0 facing away from all.

    * visibility <= 0: a dropout, the pose is NaN (unless ``dropouts`` is False);
    * 0 < visibility < ``partial_visibility``: partly visible, noise times ``partial_noise_factor``, and
      with probability ``outlier_prob`` an extra jump of ``outlier_sigma_m`` per axis;
    * otherwise: Gaussian jitter ``position_sigma_m`` per axis and a random rotation of
      ``rotation_sigma_deg`` per axis.
    """

    position_sigma_m: float = 0.0015
    rotation_sigma_deg: float = 0.2
    partial_visibility: float = 0.35
    partial_noise_factor: float = 5.0
    outlier_prob: float = 0.3
    outlier_sigma_m: float = 0.02
    dropouts: bool = True
    lighthouses: np.ndarray = field(default_factory=lambda: DEFAULT_LIGHTHOUSES.copy())

    def visibility(self, T_world_tracker) -> np.ndarray:
        """Best cosine between the sensor face and a lighthouse, (...) for poses (..., 4, 4)."""
        T = np.asarray(T_world_tracker, dtype=float)
        face = T[..., :3, 2]
        to_lh = self.lighthouses - T[..., None, :3, 3]                          # (..., L, 3)
        to_lh /= np.linalg.norm(to_lh, axis=-1, keepdims=True)
        return np.max(np.einsum("...i,...li->...l", face, to_lh), axis=-1)

    def measure(self, T_world_tracker, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """Noisy measurements (n, 4, 4) of true poses (n, 4, 4) and their visibility (n,); dropouts are NaN."""
        T = np.asarray(T_world_tracker, dtype=float).reshape(-1, 4, 4)
        n = T.shape[0]
        vis = self.visibility(T)
        scale = np.where(vis < self.partial_visibility, self.partial_noise_factor, 1.0)
        dp = rng.normal(0.0, self.position_sigma_m, (n, 3)) * scale[:, None]
        dr = rng.normal(0.0, np.radians(self.rotation_sigma_deg), (n, 3)) * scale[:, None]
        jump = (rng.random(n) < self.outlier_prob) & (vis < self.partial_visibility)
        dp += jump[:, None] * rng.normal(0.0, self.outlier_sigma_m, (n, 3))
        R = T[:, :3, :3] @ se3.axis_angle_to_matrix(dr)          # orientation jitter in the tracker frame
        out = se3.make_transform(R, T[:, :3, 3] + dp)
        if self.dropouts:
            out[vis <= 0] = np.nan                               # lost: no reading
        return out, vis


# No noise, no outliers, no dropouts: for exact-recovery tests.
PERFECT_TRACKER = ViveTracker(position_sigma_m=0.0, rotation_sigma_deg=0.0, outlier_prob=0.0,
                              partial_noise_factor=1.0, dropouts=False)
# Plain Gaussian jitter everywhere, whatever the visibility.
GAUSSIAN_TRACKER = ViveTracker(partial_visibility=-np.inf, outlier_prob=0.0, dropouts=False)


# -- calibration sessions ---------------------------------------------------------------------------
@dataclass
class CalibrationSession:
    """A simulated calibration: robot poses, VIVE readings, and the truth they were made from."""

    T_base_tool: np.ndarray          # (n, 4, 4) as the robot reports them (exact)
    T_world_tracker: np.ndarray      # (n, 4, 4) as the VIVE reports them (noisy; NaN where lost)
    X_true: np.ndarray               # T_tool_tracker
    T_world_base_true: np.ndarray
    visibility: np.ndarray           # (n,)
    tracker: ViveTracker

    @property
    def visible(self) -> np.ndarray:
        """Mask of the poses with a reading (not dropped out)."""
        return np.all(np.isfinite(self.T_world_tracker), axis=(1, 2))

    def true_tracker(self) -> np.ndarray:
        """The noise-free T_world_tracker_i = T_world_base T_base_tool_i X."""
        return self.T_world_base_true @ self.T_base_tool @ self.X_true


def ur5_tool_poses(n: int, rng: np.random.Generator, *, diversity_deg: float = 45.0) -> np.ndarray:
    """n reachable UR5 tool poses T_base_tool (n, 4, 4): positions in front of the robot, between the
    table and the hook (radius 0.35-0.75 m, azimuth 60-180 deg, height 0.1-0.55 m), the tool pointing
    down, tilted and turned by a rotation vector drawn uniformly from [-diversity_deg, diversity_deg]^3."""
    r = rng.uniform(0.35, 0.75, n)
    phi = np.radians(rng.uniform(60.0, 180.0, n))
    z = rng.uniform(0.10, 0.55, n)
    p = np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)
    far = np.linalg.norm(p, axis=1) > UR5_REACH_M
    p[far] *= (UR5_REACH_M / np.linalg.norm(p[far], axis=1))[:, None]
    down = _rot("x", np.pi)
    R = down @ se3.axis_angle_to_matrix(np.radians(rng.uniform(-diversity_deg, diversity_deg, (n, 3))))
    return se3.make_transform(R, p)


def synthetic_session(n_poses: int, *, seed: int = 0, tracker: ViveTracker | None = None,
                      diversity_deg: float = 45.0, require_visible: bool = True,
                      X_true=None, T_world_base_true=None) -> CalibrationSession:
    """A calibration session of ``n_poses`` robot poses with VIVE readings.

    ``require_visible`` (default) redraws poses whose tracker would be only partly visible, as the
    thesis' authors had to (§6.3); with False, occlusion dropouts and outliers appear.
    """
    if n_poses < 1:
        raise ValueError(f"n_poses should be at least 1, got {n_poses}")
    rng = np.random.default_rng(seed)
    tracker = ViveTracker() if tracker is None else tracker
    X = DEFAULT_X if X_true is None else se3.check_transforms(X_true, name="X_true")
    W = (DEFAULT_T_WORLD_BASE if T_world_base_true is None
         else se3.check_transforms(T_world_base_true, name="T_world_base_true"))
    poses = np.zeros((0, 4, 4))
    for _ in range(100):
        cand = ur5_tool_poses(n_poses, rng, diversity_deg=diversity_deg)
        if require_visible:
            cand = cand[tracker.visibility(W @ cand @ X) >= tracker.partial_visibility]
        poses = np.concatenate([poses, cand])[:n_poses]
        if len(poses) == n_poses:
            break
    else:
        raise RuntimeError("could not find enough visible poses; lower diversity_deg or move the lighthouses")
    measured, vis = tracker.measure(W @ poses @ X, rng)
    return CalibrationSession(poses, measured, X.copy(), W.copy(), vis, tracker)


# -- the synthetic human expert ------------------------------------------------------------------------
@dataclass
class ExpertTrajectory:
    """One demonstration in the robot base frame: times (m,) in s, positions (m, 3) in m, tracker
    orientations (m, 3, 3)."""

    t: np.ndarray
    positions: np.ndarray
    rotations: np.ndarray

    @property
    def poses(self) -> np.ndarray:
        """T_base_tracker (m, 4, 4)."""
        return se3.make_transform(self.rotations, self.positions)


def expert_trajectories(n: int = 10, *, seed: int = 0, start=EXPERT_START, goal=EXPERT_GOAL,
                        rate_hz: float = 30.0, start_sigma_m: float = 0.015, goal_sigma_m: float = 0.005,
                        duration_s=(1.6, 2.8), lift_m=(0.08, 0.20), sideways_m: float = 0.06,
                        tremor_m: float = 0.002, approach_m: float = 0.0, descent_s=(0.5, 0.9),
                        descent_overlap: float = 0.5) -> list[ExpertTrajectory]:
    """n human-like table-edge-to-hook demonstrations (thesis Fig. 6.2, 6.7), robot base frame.

    Each one: a start near ``start`` (the piece is picked where it lies, +- ``start_sigma_m`` in the
    table plane), an end near ``goal`` (the hook, +- ``goal_sigma_m``); a minimum-jerk progress
    s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 over a duration drawn from ``duration_s``, with the peak speed
    early or late (tau warped by tau^gamma, gamma in [0.8, 1.25]); the path bows up by a height from
    ``lift_m`` (lifting the meat over the table edge) and sideways by up to ``sideways_m``, with a
    slow tremor of ``tremor_m``. The tracker turns smoothly by up to 20 deg on the way.

    ``approach_m`` > 0 hangs the piece from above, as on a meat hook: the motion above then ends
    ``approach_m`` over the hook, and a second, straight-down minimum-jerk movement of that height (its
    duration drawn from ``descent_s``) lowers it onto the hook. The two movements overlap by the
    fraction ``descent_overlap`` of the descent, so the hand does not stop above the hook (a sum of
    overlapping minimum-jerk sub-movements, the usual model of a human reaching motion); the end of the
    descent is straight down. The default 0 gives exactly the demonstrations of chapter 09.
    """
    if approach_m < 0:
        raise ValueError(f"approach_m should be a height >= 0 above the goal (metres), got {approach_m}")
    if not 0.0 <= descent_overlap < 1.0:
        raise ValueError(f"descent_overlap should be in [0, 1), got {descent_overlap}")
    rng = np.random.default_rng(seed)
    start, goal = np.asarray(start, dtype=float), np.asarray(goal, dtype=float)
    line = goal - start
    up = np.array([0.0, 0.0, 1.0])
    side = np.cross(line, up)
    side /= np.linalg.norm(side)
    min_jerk = lambda u: 10 * u**3 - 15 * u**4 + 6 * u**5                    # minimum-jerk progress
    out = []
    for _ in range(n):
        # the random draws, in the order chapter 09 has always made them
        p0 = start + rng.normal(0, start_sigma_m, 3) * np.array([1.0, 1.0, 0.2])
        hook = goal + rng.normal(0, goal_sigma_m, 3)
        T = rng.uniform(*duration_s)
        gamma = rng.uniform(0.8, 1.25)
        lift, bow = rng.uniform(*lift_m), rng.uniform(-sideways_m, sideways_m)
        freq = rng.uniform(0.5, 2.0, 3)
        phase = rng.uniform(0, 2 * np.pi, 3)
        turn = np.radians(rng.uniform(-20, 20, 3))
        if approach_m > 0:
            Td = rng.uniform(*descent_s)
            t = np.arange(0.0, T + (1.0 - descent_overlap) * Td + 1e-9, 1.0 / rate_hz)
            t_descent = T - descent_overlap * Td                            # the descent starts here
        else:
            t = np.arange(0.0, T + 1e-9, 1.0 / rate_hz)
            T = t[-1]                                                       # end on the last sample
        s = min_jerk(np.clip(t / T, 0.0, 1.0) ** gamma)
        bump = np.sin(np.pi * s)
        p1 = hook + approach_m * up                                         # where the first movement ends
        path = p0 + np.outer(s, p1 - p0) + np.outer(bump * lift, up) + np.outer(bump * bow, side)
        path += tremor_m * bump[:, None] * np.sin(2 * np.pi * freq * t[:, None] + phase)
        if approach_m > 0:                                                  # then down onto the hook
            path -= np.outer(min_jerk(np.clip((t - t_descent) / (t[-1] - t_descent), 0.0, 1.0)), approach_m * up)
        R = se3.axis_angle_to_matrix(np.outer(s, turn))
        out.append(ExpertTrajectory(t, path, R))
    return out


def record_expert(trajectories, T_world_base, *, seed: int = 0, tracker: ViveTracker | None = None,
                  t0: float = 0.0, gap_s: float = 1.0) -> list[tuple[np.ndarray, np.ndarray]]:
    """What the VIVE logs for each demonstration: [(timestamps (m,), T_world_tracker (m, 4, 4))], noisy.

    Timestamps run on one clock from ``t0`` with ``gap_s`` between demonstrations. Readings that drop
    out are removed from the log (a real log has no line for them).
    """
    rng = np.random.default_rng(seed)
    tracker = ViveTracker() if tracker is None else tracker
    logs, clock = [], t0
    for traj in trajectories:
        measured, _ = tracker.measure(np.asarray(T_world_base) @ traj.poses, rng)
        keep = np.all(np.isfinite(measured), axis=(1, 2))
        logs.append((clock + traj.t[keep], measured[keep]))
        clock += traj.t[-1] + gap_s
    return logs


# -- tracker logs (CSV) -------------------------------------------------------------------------------
class TrackerLogError(ValueError):
    """A tracker log that cannot be trusted; the message names the file and the row."""


@dataclass
class TrackerLog:
    """A validated log: timestamps (m,) in s, strictly increasing, and poses (m, 4, 4)."""

    timestamps: np.ndarray
    poses: np.ndarray

    @property
    def positions(self) -> np.ndarray:
        return se3.translation(self.poses)


def write_tracker_csv(path, timestamps, poses, *, max_abs_position_m: float = 10.0) -> Path:
    """Write poses (m, 4, 4) with their timestamps (m,) as ``timestamp,x,y,z,qw,qx,qy,qz`` rows, atomically
    (an interrupted write keeps the old file). Refuses what :func:`read_tracker_csv` would refuse."""
    poses = se3.check_transforms(np.asarray(poses, dtype=float).reshape(-1, 4, 4), name="poses")
    timestamps = np.asarray(timestamps, dtype=float).reshape(-1)
    if timestamps.shape[0] != poses.shape[0]:
        raise TrackerLogError(f"{timestamps.shape[0]} timestamps for {poses.shape[0]} poses")
    if poses.shape[0] == 0:   # a header alone: read_tracker_csv refuses it ("no data rows")
        raise TrackerLogError("no poses to write: a tracker log needs at least one row")
    # refuse what read_tracker_csv would refuse, so that every written log can be read back
    if not np.all(np.isfinite(timestamps)) or np.any(np.diff(timestamps) <= 0):
        raise TrackerLogError("timestamps must be finite and strictly increasing")
    xyz, q = se3.pose_to_xyz_quat(poses)
    if np.abs(xyz).max(initial=0.0) > max_abs_position_m:
        raise TrackerLogError(f"a position is more than {max_abs_position_m:g} m from the origin; positions must be "
                              "in metres (read_tracker_csv would refuse this log)")
    path = Path(path)
    with atomic_write(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(CSV_COLUMNS)
        for ti, p, qi in zip(timestamps, xyz, q):
            w.writerow([repr(float(ti))] + [repr(float(v)) for v in p] + [repr(float(v)) for v in qi])
    return path


def read_tracker_csv(path, *, max_abs_position_m: float = 10.0, quat_tol: float = 1e-3) -> TrackerLog:
    """Read and validate a ``timestamp,x,y,z,qw,qx,qy,qz`` log (header required).

    Rejected, with file and row in the message: a wrong header, a row of the wrong length, text or NaN
    or inf, timestamps that do not strictly increase, a position beyond ``max_abs_position_m`` (a
    VIVE room is a few metres across, so such values are almost surely millimetres), and quaternions
    whose norm is off 1 by more than ``quat_tol`` (they are renormalised when within it).
    """
    path = Path(path)
    if not path.is_file():
        raise TrackerLogError(f"{path}: no such file")
    try:
        with path.open(newline="", encoding="utf-8-sig") as f:   # -sig: a UTF-8 BOM (as Excel writes) is dropped
            rows = list(csv.reader(f))
    except UnicodeDecodeError as exc:
        raise TrackerLogError(f"{path}: not a UTF-8 text file (byte {exc.start}); expected a CSV log with the "
                              f"header {','.join(CSV_COLUMNS)}") from None
    except csv.Error as exc:
        raise TrackerLogError(f"{path}: not a readable CSV file ({exc})") from None
    if not rows:
        raise TrackerLogError(f"{path}: the file is empty; expected a header {','.join(CSV_COLUMNS)}")
    header = tuple(c.strip().lower() for c in rows[0])
    if header != CSV_COLUMNS:
        got = ",".join(rows[0])          # repr: a quoted cell may hold a newline or a terminal escape
        raise TrackerLogError(f"{path}, row 1: header should be {','.join(CSV_COLUMNS)}, "
                              f"got {got[:120]!r}{' ...' if len(got) > 120 else ''}")
    data = []
    for number, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        where = f"{path}, row {number}"
        if len(row) != len(CSV_COLUMNS):
            raise TrackerLogError(f"{where}: expected {len(CSV_COLUMNS)} values, got {len(row)}")
        try:
            values = [float(c) for c in row]
        except ValueError:
            raise TrackerLogError(f"{where}: not a number in {row}") from None
        for name, v in zip(CSV_COLUMNS, values):
            if not math.isfinite(v):
                raise TrackerLogError(f"{where}: {name} is {v}")
        if data and values[0] <= data[-1][0]:
            raise TrackerLogError(f"{where}: timestamp {values[0]!r} does not increase (previous {data[-1][0]!r})")
        xyz = values[1:4]
        if max(abs(v) for v in xyz) > max_abs_position_m:
            raise TrackerLogError(f"{where}: position {xyz} is more than {max_abs_position_m:g} m from the origin; "
                                  "positions must be in metres (is this log in millimetres?)")
        qn = math.sqrt(sum(v * v for v in values[4:]))
        if abs(qn - 1.0) > quat_tol:
            raise TrackerLogError(f"{where}: quaternion (qw, qx, qy, qz) = {values[4:]} has norm {qn:.6g}, "
                                  "not 1 (is the order qw, qx, qy, qz?)")
        data.append(values)
    if not data:
        raise TrackerLogError(f"{path}: no data rows after the header")
    a = np.array(data)
    return TrackerLog(a[:, 0], se3.pose_from_xyz_quat(a[:, 1:4], a[:, 4:]))

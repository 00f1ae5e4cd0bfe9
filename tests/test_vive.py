"""Simulated VIVE tracker, calibration sessions, the synthetic expert, and tracker-log reading/writing."""

from __future__ import annotations

import numpy as np
import pytest

from irl_course.robot import se3, vive
from irl_course.robot.vive import TrackerLogError


def test_tracker_jitter_has_the_stated_size():
    rng = np.random.default_rng(0)
    T = np.repeat(vive.DEFAULT_T_WORLD_BASE[None] @ vive.ur5_tool_poses(1, rng) @ vive.DEFAULT_X, 4000, axis=0)
    tracker = vive.GAUSSIAN_TRACKER
    measured, _ = tracker.measure(T, rng)
    dp = se3.translation(measured) - se3.translation(T)
    np.testing.assert_allclose(dp.std(axis=0), tracker.position_sigma_m, rtol=0.1)
    dr = se3.matrix_to_axis_angle(np.swapaxes(se3.rotation(T), 1, 2) @ se3.rotation(measured))
    np.testing.assert_allclose(np.degrees(dr.std(axis=0)), tracker.rotation_sigma_deg, rtol=0.1)
    se3.check_transforms(measured)


def test_occlusion_dropouts_and_outliers():
    tracker = vive.ViveTracker(lighthouses=np.array([[0.0, 10.0, 0.0]]))    # one lighthouse straight up
    up = se3.make_transform(se3.axis_angle_to_matrix(np.array([-np.pi / 2, 0, 0])), [0, 0, 0])  # face (z) -> +y
    down = se3.make_transform(se3.axis_angle_to_matrix(np.array([np.pi / 2, 0, 0])), [0, 0, 0])
    grazing = se3.make_transform(se3.axis_angle_to_matrix(np.array([-np.radians(10), 0, 0])), [0, 0, 0])
    assert tracker.visibility(up) == pytest.approx(1.0)
    assert tracker.visibility(down) == pytest.approx(-1.0)
    rng = np.random.default_rng(1)
    m, vis = tracker.measure(np.stack([up, down]), rng)
    assert np.all(np.isfinite(m[0])) and np.all(np.isnan(m[1]))
    partly, _ = tracker.measure(np.repeat(grazing[None], 2000, axis=0), rng)
    err = np.linalg.norm(se3.translation(partly), axis=1)
    clean, _ = tracker.measure(np.repeat(up[None], 2000, axis=0), rng)
    err_clean = np.linalg.norm(se3.translation(clean), axis=1)
    assert np.median(err) > 3 * np.median(err_clean)               # partly visible: noisier ...
    assert np.mean(err > 0.02) > 0.1 and np.mean(err_clean > 0.02) == 0   # ... and with outliers


def test_session_is_consistent_reachable_and_diverse():
    s = vive.synthetic_session(12, seed=0, tracker=vive.PERFECT_TRACKER)
    se3.check_transforms(s.T_base_tool)
    np.testing.assert_allclose(s.T_world_tracker, s.true_tracker(), atol=1e-12)
    assert np.all(np.linalg.norm(se3.translation(s.T_base_tool), axis=1) <= vive.UR5_REACH_M + 1e-12)
    angles = se3.rotation_distance(s.T_base_tool[:, None, :3, :3], s.T_base_tool[None, :, :3, :3])
    assert np.degrees(angles.max()) > 60
    assert np.all(s.visibility >= s.tracker.partial_visibility)
    again = vive.synthetic_session(12, seed=0, tracker=vive.PERFECT_TRACKER)
    np.testing.assert_array_equal(again.T_base_tool, s.T_base_tool)
    low = vive.synthetic_session(12, seed=0, diversity_deg=5)
    spread = se3.rotation_distance(low.T_base_tool[:, None, :3, :3], low.T_base_tool[None, :, :3, :3])
    assert np.degrees(spread.max()) < 20


def test_expert_trajectories_are_human_like():
    trajs = vive.expert_trajectories(10, seed=0)
    assert len(trajs) == 10
    starts = np.array([t.positions[0] for t in trajs])
    ends = np.array([t.positions[-1] for t in trajs])
    assert np.all(np.linalg.norm(starts - vive.EXPERT_START, axis=1) < 0.06)
    assert np.all(np.linalg.norm(ends - vive.EXPERT_GOAL, axis=1) < 0.03)
    assert starts.std(axis=0)[:2].min() > 1e-3                        # start points vary
    durations = np.array([t.t[-1] for t in trajs])
    assert durations.std() > 0.1                                       # speeds vary
    for t in trajs:
        v = np.diff(t.positions, axis=0) / np.diff(t.t)[:, None]
        speed = np.linalg.norm(v, axis=1)
        assert speed[0] < 0.3 * speed.max() and speed[-1] < 0.3 * speed.max()   # starts and stops smoothly
        assert np.max(np.linalg.norm(np.diff(v, axis=0), axis=1)) < 0.5 * speed.max()   # no jumps
        mid = t.positions[len(t.positions) // 2]
        line_mid = 0.5 * (t.positions[0] + t.positions[-1])
        assert mid[2] > line_mid[2] + 0.04                             # lifted over the table edge
        se3.check_rotations(t.rotations)


def test_record_expert_logs_world_frame():
    trajs = vive.expert_trajectories(3, seed=1)
    logs = vive.record_expert(trajs, vive.DEFAULT_T_WORLD_BASE, seed=1, tracker=vive.PERFECT_TRACKER)
    assert len(logs) == 3
    t_all = np.concatenate([t for t, _ in logs])
    assert np.all(np.diff(t_all) > 0)
    np.testing.assert_allclose(se3.translation(logs[0][1]),
                               se3.transform_points(vive.DEFAULT_T_WORLD_BASE, trajs[0].positions), atol=1e-12)


def test_csv_round_trip(tmp_path):
    rng = np.random.default_rng(2)
    T = se3.make_transform(se3.random_rotations(rng, 20), rng.uniform(-2, 2, (20, 3)))
    t = np.cumsum(rng.uniform(0.01, 0.02, 20))
    path = vive.write_tracker_csv(tmp_path / "log.csv", t, T)
    assert path.read_text().splitlines()[0] == "timestamp,x,y,z,qw,qx,qy,qz"
    log = vive.read_tracker_csv(path)
    np.testing.assert_array_equal(log.timestamps, t)
    np.testing.assert_allclose(log.poses, T, atol=1e-14)
    np.testing.assert_allclose(log.positions, se3.translation(T), atol=1e-15)


GOOD = "0.0,0.1,0.2,0.3,1,0,0,0\n"


@pytest.mark.parametrize("body, message", [
    ("time,x,y,z,qw,qx,qy,qz\n" + GOOD, "row 1: header"),
    (GOOD + "0.1,313.0,786.5,83.0,1,0,0,0\n", "row 3: .*millimetres"),
    (GOOD + "0.1,nan,0.2,0.3,1,0,0,0\n", "row 3: x is nan"),
    (GOOD + "0.1,0.1,0.2,inf,1,0,0,0\n", "row 3: z is inf"),
    (GOOD + "0.0,0.1,0.2,0.3,1,0,0,0\n", "row 3: timestamp 0.0 does not increase"),
    (GOOD + "0.1,0.1,0.2,0.3,1,1,0,0\n", "row 3: quaternion .* norm 1.41421"),
    (GOOD + "0.1,0.1,0.2,0.3,1,0,0\n", "row 3: expected 8 values, got 7"),
    (GOOD + "0.1,0.1,abc,0.3,1,0,0,0\n", "row 3: not a number"),
    ("", "empty"),
    ("", "no data rows"),
])
def test_csv_validation_names_file_and_row(tmp_path, body, message):
    path = tmp_path / "bad.csv"
    header = "" if message == "empty" else "timestamp,x,y,z,qw,qx,qy,qz\n"
    path.write_text(header + body if not body.startswith("time,") else body)
    with pytest.raises(TrackerLogError, match=message) as info:
        vive.read_tracker_csv(path)
    assert "bad.csv" in str(info.value)


def test_csv_renormalises_nearly_unit_quaternions(tmp_path):
    path = tmp_path / "ok.csv"
    path.write_text("timestamp,x,y,z,qw,qx,qy,qz\n0.0,0.1,0.2,0.3,1.0004,0,0,0\n")
    se3.check_transforms(vive.read_tracker_csv(path).poses, atol=1e-12)


def test_writer_rejects_mismatched_lengths(tmp_path):
    with pytest.raises(TrackerLogError, match="3 timestamps for 2 poses"):
        vive.write_tracker_csv(tmp_path / "x.csv", [0.0, 1.0, 2.0], np.stack([np.eye(4)] * 2))

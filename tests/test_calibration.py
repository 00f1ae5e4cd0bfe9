"""Hand-eye calibration: exact recovery, noisy accuracy, degenerate input, residuals, and the command line."""

from __future__ import annotations

import json

import numpy as np
import pytest

from irl_course.robot import calibrate_cli, calibration, se3, vive
from irl_course.robot.calibration import CalibrationError


@pytest.fixture(scope="module")
def exact():
    return vive.synthetic_session(12, seed=0, tracker=vive.PERFECT_TRACKER)


@pytest.mark.parametrize("method", ["tsai_lenz", "park_martin"])
@pytest.mark.parametrize("pairs", ["all", "consecutive"])
def test_noise_free_recovery(exact, method, pairs):
    cal = calibration.calibrate(exact.T_base_tool, exact.T_world_tracker, method=method, pairs=pairs)
    np.testing.assert_allclose(cal.X, exact.X_true, atol=1e-9)
    np.testing.assert_allclose(cal.T_world_base, exact.T_world_base_true, atol=1e-9)
    assert cal.residuals.summary()["pose_translation_mm_max"] < 1e-6


@pytest.mark.parametrize("seed", range(3))
def test_noise_free_recovery_random_truth(seed):
    """Random X and T_world_base, including X turned by 180 deg (where the printed Eq. 6.6 breaks)."""
    rng = np.random.default_rng(seed)
    X = se3.make_transform(se3.random_rotations(rng), rng.normal(0, 0.1, 3))
    if seed == 0:
        X[:3, :3] = se3.axis_angle_to_matrix(np.pi * np.array([0.0, 0.6, 0.8]))
    W = se3.make_transform(se3.random_rotations(rng), rng.normal(0, 1.0, 3))
    s = vive.synthetic_session(5, seed=seed, tracker=vive.PERFECT_TRACKER, X_true=X, T_world_base_true=W,
                               require_visible=False)
    for method in ("tsai_lenz", "park_martin"):
        cal = calibration.calibrate(s.T_base_tool, s.T_world_tracker, method=method)
        np.testing.assert_allclose(cal.X, X, atol=1e-9)
        np.testing.assert_allclose(cal.T_world_base, W, atol=1e-9)


def test_motion_pairs_satisfy_ax_equals_xb(exact):
    A, B, ij = calibration.motion_pairs(exact.T_base_tool, exact.T_world_tracker)
    assert A.shape == B.shape == (66, 4, 4) and ij.shape == (66, 2)
    np.testing.assert_allclose(A @ exact.X_true, exact.X_true @ B, atol=1e-12)
    i, j = ij[5]
    np.testing.assert_allclose(A[5], np.linalg.inv(exact.T_base_tool[i]) @ exact.T_base_tool[j], atol=1e-12)


def test_the_classic_inverse_slip_is_not_silent(exact):
    """Passing the tracker poses inverted (T_tracker_world) must not give a plausible calibration."""
    wrong = se3.inverse(exact.T_world_tracker)
    try:
        cal = calibration.calibrate(exact.T_base_tool, wrong)
    except CalibrationError:
        return
    assert cal.residuals.summary()["pose_translation_mm_rms"] > 50.0   # residuals give it away


def test_noisy_accuracy_12_poses():
    """Target: 1.5 mm / 0.2 deg jitter, 12 poses: mean true error of X <= 2 mm and <= 0.25 deg (here 8 seeds)."""
    et, er = [], []
    for seed in range(8):
        s = vive.synthetic_session(12, seed=100 + seed)
        cal = calibration.calibrate(s.T_base_tool, s.T_world_tracker)
        dt, dr = se3.pose_errors(cal.X, s.X_true)
        et.append(1e3 * dt)
        er.append(np.degrees(dr))
    assert np.mean(et) <= 2.0 and np.mean(er) <= 0.25, (np.mean(et), np.mean(er))


def test_more_poses_help():
    def mean_error(n):
        return np.mean([1e3 * se3.pose_errors(calibration.calibrate(s.T_base_tool, s.T_world_tracker).X, s.X_true)[0]
                        for s in (vive.synthetic_session(n, seed=k) for k in range(6))])
    assert mean_error(12) < mean_error(4)


def test_world_to_base_uses_a_rotation_mean(exact):
    s = vive.synthetic_session(6, seed=1)
    X = calibration.tsai_lenz(s.T_base_tool, s.T_world_tracker)
    W = calibration.world_to_base(s.T_base_tool, s.T_world_tracker, X)
    se3.check_transforms(W, atol=1e-10)


def test_to_base_points_and_poses(exact):
    W = exact.T_world_base_true
    p_base = np.array([[0.1, 0.5, 0.2], [-0.3, 0.2, 0.4]])
    p_world = se3.transform_points(W, p_base)
    np.testing.assert_allclose(calibration.to_base(p_world, W), p_base, atol=1e-12)
    T_world = exact.true_tracker()
    np.testing.assert_allclose(calibration.to_base(T_world, W), exact.T_base_tool @ exact.X_true, atol=1e-12)
    with pytest.raises(CalibrationError, match="shape"):
        calibration.to_base(np.zeros((2, 2)), W)


# -- degenerate input: a clear error, never a silent identity ---------------------------------------
def _rotz(theta):
    theta = np.asarray(theta, dtype=float)
    return se3.axis_angle_to_matrix(np.stack([0 * theta, 0 * theta, theta], axis=-1))


def _session_from(T_base_tool):
    return T_base_tool, vive.DEFAULT_T_WORLD_BASE @ T_base_tool @ vive.DEFAULT_X


def test_too_few_poses(exact):
    with pytest.raises(CalibrationError, match="at least 3 poses"):
        calibration.calibrate(exact.T_base_tool[:2], exact.T_world_tracker[:2])


def test_different_lengths(exact):
    with pytest.raises(CalibrationError, match="different lengths: 12 robot poses .* 11 tracker"):
        calibration.calibrate(exact.T_base_tool, exact.T_world_tracker[:11])


def test_rotations_about_one_axis():
    rng = np.random.default_rng(0)
    T = se3.make_transform(_rotz(rng.uniform(-1, 1, 8)) @ se3.axis_angle_to_matrix(np.array([np.pi, 0, 0])),
                           rng.uniform(-0.5, 0.5, (8, 3)))
    with pytest.raises(CalibrationError, match="one axis"):
        calibration.calibrate(*_session_from(T))


def test_rotations_about_one_axis_with_noise():
    rng = np.random.default_rng(1)
    T = se3.make_transform(_rotz(rng.uniform(-1, 1, 8)), rng.uniform(-0.5, 0.5, (8, 3)))
    A, B = _session_from(T)
    B, _ = vive.GAUSSIAN_TRACKER.measure(B, rng)
    with pytest.raises(CalibrationError, match="one axis"):
        calibration.calibrate(A, B)


def test_identical_poses(exact):
    T = np.repeat(exact.T_base_tool[:1], 6, axis=0)
    with pytest.raises(CalibrationError, match="identical poses or pure translations"):
        calibration.calibrate(*_session_from(T))


def test_pure_translations():
    rng = np.random.default_rng(2)
    T = se3.make_transform(np.eye(3), rng.uniform(-0.5, 0.5, (6, 3)))
    with pytest.raises(CalibrationError, match="pure translations"):
        calibration.calibrate(*_session_from(T))


@pytest.mark.parametrize("value", [np.nan, np.inf])
def test_nan_and_inf(exact, value):
    B = exact.T_world_tracker.copy()
    B[3, 0, 3] = value
    with pytest.raises(CalibrationError, match=r"T_world_tracker\[3\] contains NaN or inf"):
        calibration.calibrate(exact.T_base_tool, B)


def test_dropouts_are_nan_and_refused():
    s = vive.synthetic_session(12, seed=3, require_visible=False, diversity_deg=150)
    assert not s.visible.all()
    with pytest.raises(CalibrationError, match="NaN"):
        calibration.calibrate(s.T_base_tool, s.T_world_tracker)
    ok = s.visible
    calibration.calibrate(s.T_base_tool[ok], s.T_world_tracker[ok])


def test_non_orthonormal_rotation(exact):
    A = exact.T_base_tool.copy()
    A[2, :3, :3] *= 1.01
    with pytest.raises(CalibrationError, match=r"rotation block of T_base_tool\[2\] is not orthonormal"):
        calibration.calibrate(A, exact.T_world_tracker)


def test_shuffled_tracker_poses(exact):
    with pytest.raises(CalibrationError, match="do not match"):
        calibration.calibrate(exact.T_base_tool, exact.T_world_tracker[::-1])


def test_bad_shape_and_method(exact):
    with pytest.raises(CalibrationError, match=r"shape \(n, 4, 4\)"):
        calibration.calibrate(exact.T_base_tool[:, :3, :3], exact.T_world_tracker)
    with pytest.raises(CalibrationError, match="method"):
        calibration.calibrate(exact.T_base_tool, exact.T_world_tracker, method="magic")


# -- the command line --------------------------------------------------------------------------------
def _write(tmp_path, session):
    t = np.arange(len(session.T_base_tool), dtype=float)
    poses = vive.write_tracker_csv(tmp_path / "poses.csv", t, session.T_base_tool)
    tracker = vive.write_tracker_csv(tmp_path / "tracker.csv", t + 0.01, session.T_world_tracker)
    return str(poses), str(tracker)


def test_cli_calibrates_and_writes_json(tmp_path, capsys, exact):
    poses, tracker = _write(tmp_path, exact)
    out = tmp_path / "result.json"
    assert calibrate_cli.main([poses, tracker, "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "X = T_tool_tracker" in text and "T_world_base" in text and "residual" in text
    doc = json.loads(out.read_text())
    np.testing.assert_allclose(doc["X_T_tool_tracker"]["matrix"], exact.X_true, atol=1e-9)
    np.testing.assert_allclose(doc["T_world_base"]["matrix"], exact.T_world_base_true, atol=1e-9)
    assert doc["residuals"]["pose_translation_mm_rms"] < 1e-6


def test_cli_park_martin(tmp_path, capsys):
    poses, tracker = _write(tmp_path, vive.synthetic_session(8, seed=4))
    assert calibrate_cli.main([poses, tracker, "--method", "park_martin"]) == 0
    assert "park_martin, 8 poses" in capsys.readouterr().out


def test_cli_reports_bad_input(tmp_path, capsys, exact):
    poses, tracker = _write(tmp_path, exact)
    short = vive.write_tracker_csv(tmp_path / "short.csv", np.arange(5.0), exact.T_world_tracker[:5])
    assert calibrate_cli.main([poses, str(short)]) == 2
    assert "12 poses but" in capsys.readouterr().err
    mm = tmp_path / "mm.csv"
    mm.write_text("timestamp,x,y,z,qw,qx,qy,qz\n0.0,313.0,786.5,83.0,1,0,0,0\n")
    assert calibrate_cli.main([poses, str(mm)]) == 2
    assert "millimetres" in capsys.readouterr().err
    assert calibrate_cli.main([poses, str(tmp_path / "missing.csv")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_demo_step_runs(tmp_path, monkeypatch, capsys):
    from irl_course.tour.ch09 import demo_step

    monkeypatch.setenv("IRL_COURSE_OUTPUTS", str(tmp_path))
    demo_step(0)
    out = capsys.readouterr().out
    assert "true error of X:" in out
    assert (tmp_path / "ch09_calibration_poses.png").exists()

"""The meat-hook expert pipeline (irl_course.capstone.demonstrations) and its shipped artefact."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from portable import assert_k_of_n, seeds

from irl_course.capstone import demonstrations as mhd
from irl_course.robot import calibration, se3, vive
from irl_course.robot import trajectory_metrics as tm

G = vive.EXPERT_GOAL


@pytest.fixture(scope="module")
def shipped() -> mhd.MeatHookDemos:
    return mhd.load_artefact()


@pytest.fixture(scope="module")
def fresh(shipped) -> mhd.MeatHookDemos:
    return mhd.run_pipeline(shipped.seed, shipped.settings)


def _assert_same(a: mhd.MeatHookDemos, b: mhd.MeatHookDemos, atol: float = 1e-9) -> None:
    assert len(a.paths) == len(b.paths)
    for p, q in zip(a.paths, b.paths):
        assert p.shape == q.shape
        np.testing.assert_allclose(p, q, rtol=0, atol=atol)
    for p, q in zip(a.ground_truth, b.ground_truth):
        np.testing.assert_allclose(p, q, rtol=0, atol=atol)
    np.testing.assert_allclose(a.T_world_base, b.T_world_base, rtol=0, atol=atol)


# -- the artefact --------------------------------------------------------------------------------
def test_artefact_is_small_and_loads_as_float64_metres(shipped):
    assert mhd.ARTEFACT_PATH.stat().st_size < 200_000
    paths = mhd.load_demonstrations()
    assert isinstance(paths, list) and len(paths) == 10 == shipped.settings.n_demos
    for p in paths:
        assert p.dtype == np.float64 and p.ndim == 2 and p.shape[1] == 3
        assert 2 <= len(p) <= 76                          # reaches the hook within the thesis's 75 steps
        steps = np.linalg.norm(np.diff(p, axis=0), axis=1)
        assert steps.max() <= 0.02 + 1e-9 and np.median(steps) > 0.019


def test_artefact_matches_a_fresh_regeneration(shipped, fresh):
    _assert_same(shipped, fresh)
    np.testing.assert_allclose(shipped.X, fresh.X, rtol=0, atol=1e-9)


def test_shipped_logs_give_the_artefact(shipped):
    """Stages 3-5 on the shipped CSV logs reproduce the shipped demonstrations (what --from-logs runs)."""
    paths, cal = mhd.demonstrations_from_logs(mhd.LOG_DIR, shipped.settings)
    assert len(paths) == len(shipped.paths)
    for p, q in zip(paths, shipped.paths):
        np.testing.assert_allclose(p, q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(cal.T_world_base, shipped.T_world_base, rtol=0, atol=1e-9)
    assert sum(f.stat().st_size for f in mhd.LOG_DIR.glob("*.csv")) < 200_000


def test_make_script_from_logs(tmp_path, shipped, capsys):
    from benchmarks import make_meat_hook_demos

    out = tmp_path / "demos.npz"
    assert make_meat_hook_demos.main(["--from-logs", "--seed", str(shipped.seed), "--out", str(out)]) == 0
    assert '"mode": "from_logs"' in capsys.readouterr().out
    _assert_same(mhd.load_artefact(out), shipped)
    assert not list(tmp_path.glob(".*.tmp"))             # the temporary file was renamed, not left behind


# -- the calibration error -------------------------------------------------------------------------
def test_shipped_calibration_error_meets_target(shipped):
    e = shipped.error()
    assert e["mean_mm"] <= mhd.ERROR_TARGET_MM, e
    assert e["max_mm"] < 15.0, e
    assert e["calibration_shift_mean_mm"] < 5.0, e


@pytest.mark.learning
@pytest.mark.numpy_only
def test_calibration_error_target_holds_over_seeds():
    """Mean point-to-path error within 3 mm at chapter 09's default noise, 16 poses: 4 of 5 seeds (measured:
    40 of 40 seeds, worst 2.69 mm; 12 poses missed on 2 of 40; over seed offsets 0-20, 84 of 85 single runs,
    so 4 of 5 fails about 0.15 % of the time)."""
    errors = (mhd.run_pipeline(s).error()["mean_mm"] for s in seeds(1, 2, 3, 4, 5))
    assert_k_of_n(errors, lambda e: e <= mhd.ERROR_TARGET_MM, 4, "mean error of the demonstrations (mm)")


def test_error_measures_distance_to_the_true_path():
    path = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]])
    pts = np.array([[0.5, 0.3, 0.0], [1.2, 0.5, 0.0], [-0.1, 0.0, 0.4], [1.0, 1.0, 0.0]])
    np.testing.assert_allclose(mhd.point_to_path_distance(pts, path), [0.3, 0.2, np.hypot(0.1, 0.4), 0.0])
    e = mhd.demonstration_error([pts[:2]], [path])
    assert e["mean_mm"] == pytest.approx(250.0) and e["max_mm"] == pytest.approx(300.0)


def test_point_to_path_distance_is_the_trajectory_metrics_one():
    """One polyline distance in the package: the pipeline's error uses trajectory_metrics'."""
    rng = np.random.default_rng(3)
    path, pts = np.cumsum(rng.normal(0, 0.02, (40, 3)), axis=0), rng.normal(0, 0.1, (25, 3))
    np.testing.assert_array_equal(mhd.point_to_path_distance(pts, path), tm.distances_to_path(path, pts))
    assert mhd.point_to_path_distance(pts[:1], path)[0] == pytest.approx(tm.min_distance_to_point(path, pts[0]))


def test_resampled_path_with_a_tiny_remainder_passes_validation():
    """A remainder under 1 % of a step used to be merged into the last step (0.0201 m > 0.02 m), and
    validate_demonstrations refused the demonstration."""
    direction = (vive.EXPERT_START - G) / np.linalg.norm(vive.EXPERT_START - G)
    length = 0.02 * np.round(np.linalg.norm(vive.EXPERT_START - G) / 0.02) + 1e-4
    line = G + np.linspace(length, 0.0, 50)[:, None] * direction
    path = mhd.resample(line, mhd.STEP_M)
    mhd.validate_demonstrations([path])
    assert np.linalg.norm(np.diff(path, axis=0), axis=1).max() <= mhd.STEP_M * (1 + 1e-12)


def _logs(tmp_path, settings, seed=0):
    seeds = mhd.stage_seeds(seed)
    demos = mhd.ground_truth_demonstrations(settings, seed=seeds["human"])
    mhd.write_logs(tmp_path, mhd.record_demonstrations(demos, settings, seed=seeds["tracker"]),
                   mhd.calibration_session(settings, seed=seeds["session"]))
    return tmp_path


def test_calibration_is_checked_against_the_declared_tracker_noise(tmp_path):
    """A 2-deg tracker's calibration is within what its declared noise explains; checked against the
    default 0.2 deg the same logs look suspect (CalibrationWarning)."""
    noisy = mhd.with_settings(n_demos=1, rotation_sigma_deg=2.0)
    log_dir = _logs(tmp_path, noisy)
    with warnings.catch_warnings():
        warnings.simplefilter("error", calibration.CalibrationWarning)
        mhd.demonstrations_from_logs(log_dir, noisy)
    with pytest.warns(calibration.CalibrationWarning, match="declared tracker noise of 0.2 deg"):
        mhd.demonstrations_from_logs(log_dir, mhd.with_settings(n_demos=1))


def _snapshot(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def test_failed_validation_leaves_the_shipped_logs_untouched(tmp_path, monkeypatch):
    settings = mhd.with_settings(n_demos=2, n_poses=8)
    log_dir = _logs(tmp_path / "logs", settings, seed=1)
    (log_dir / "demo_05.csv").write_text("an old log the new run would remove\n")
    before = _snapshot(log_dir)

    def refuse(paths, **kwargs):
        raise ValueError("refused for the test")

    monkeypatch.setattr(mhd, "validate_demonstrations", refuse)
    with pytest.raises(ValueError, match="refused for the test"):
        mhd.run_pipeline(2, settings, log_dir=log_dir)
    assert _snapshot(log_dir) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["logs"]          # no temporary folder left behind


def test_run_pipeline_swaps_in_the_new_logs_after_validation(tmp_path):
    settings = mhd.with_settings(n_demos=2, n_poses=8)
    log_dir = _logs(tmp_path / "logs", settings, seed=1)
    (log_dir / "demo_05.csv").write_text("stale\n")
    (log_dir / "notes.txt").write_text("not a log: kept\n")
    result = mhd.run_pipeline(2, settings, log_dir=log_dir)
    assert sorted(p.name for p in log_dir.iterdir()) == sorted(
        [mhd.ROBOT_LOG, mhd.TRACKER_LOG, "demo_00.csv", "demo_01.csv", "notes.txt"])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["logs"]
    paths, _ = mhd.demonstrations_from_logs(log_dir, settings)
    for p, q in zip(paths, result.paths):
        np.testing.assert_array_equal(p, q)
    fresh = mhd.run_pipeline(2, settings, log_dir=tmp_path / "new" / "logs")  # a folder not there yet
    for p, q in zip(fresh.paths, result.paths):
        np.testing.assert_array_equal(p, q)


def test_exact_tracker_and_true_calibration_recover_the_truth(tmp_path):
    """With a perfect tracker, stage 4 by Eq. 6.1 with the true T_world_base gives back the true points."""
    demos = vive.expert_trajectories(2, seed=4, approach_m=0.05)
    logs = vive.record_expert(demos, vive.DEFAULT_T_WORLD_BASE, tracker=vive.PERFECT_TRACKER)
    vive.write_tracker_csv(tmp_path / "d.csv", *logs[1])
    mapped = mhd.map_to_base(vive.read_tracker_csv(tmp_path / "d.csv"), vive.DEFAULT_T_WORLD_BASE)
    np.testing.assert_allclose(mapped, demos[1].positions, atol=1e-12)
    offset = se3.make_transform(np.eye(3), [0.0, 0.0, -0.03])       # a point 3 cm below the tracker
    below = mhd.map_to_base(vive.read_tracker_csv(tmp_path / "d.csv"), vive.DEFAULT_T_WORLD_BASE, T_tracker_point=offset)
    np.testing.assert_allclose(np.linalg.norm(below - mapped, axis=1), 0.03, atol=1e-12)


# -- the demonstrations' shape: start spread, hook from above ----------------------------------------
def test_demonstrations_end_on_the_hook_from_above(shipped):
    for i, p in enumerate(shipped.paths):
        assert np.linalg.norm(p[-1] - G) < 0.02, i
        last = np.diff(p[-3:], axis=0)                               # the last two steps
        assert np.all(last[:, 2] < 0), (i, last)                     # go down ...
        assert np.all(-last[:, 2] >= 0.9 * np.linalg.norm(last, axis=1)), (i, last)   # ... nearly vertically
        # the env's success test (a step into the 2 cm ball that started above the tip and went down)
        prev, cur = p[:-1], p[1:]
        hit = ((np.linalg.norm(cur - G, axis=1) <= 0.02) & (prev[:, 2] > G[2]) & (prev[:, 2] - cur[:, 2] >= 0.002)
               & (cur[:, 2] >= G[2] - 0.01))
        assert hit.any(), i
    for g in shipped.ground_truth:                                   # the truth: the last 3 cm straight down
        above = g[g[:, 2] <= g[-1, 2] + 0.03]
        tail = above[np.argmax(np.linalg.norm(above[:, :2] - g[-1, :2], axis=1) < 2e-3):]
        assert tail[0, 2] - g[-1, 2] > 0.025


def test_demonstrations_start_at_the_table_edge_with_a_human_spread(shipped):
    starts = np.array([p[0] for p in shipped.paths])
    assert np.all(np.linalg.norm(starts - vive.EXPERT_START, axis=1) < 0.06)
    assert np.all(starts.std(axis=0)[:2] > 0.004)                 # a hand, not a robot: the starts differ
    durations = np.array([len(g) for g in shipped.ground_truth]) / shipped.settings.rate_hz
    assert durations.std() > 0.1                                  # and so do the speeds
    lengths = {len(p) for p in shipped.paths}
    assert len(lengths) > 2                                       # and the paths


def test_trim_dwells_merges_rest_at_either_end():
    rng = np.random.default_rng(0)
    move = np.linspace([0.0, 0.0, 0.0], [0.2, 0.0, 0.0], 11)
    rest0 = rng.normal(0.0, 0.001, (8, 3))
    rest1 = move[-1] + rng.normal(0.0, 0.001, (8, 3))
    path = np.concatenate([rest0, move[1:-1], rest1])
    out = mhd.trim_dwells(path, 0.01)
    assert len(out) == 9 + 2
    np.testing.assert_allclose(out[0], rest0.mean(axis=0))
    np.testing.assert_allclose(out[-1], rest1.mean(axis=0))
    np.testing.assert_array_equal(out[1:-1], move[1:-1])
    assert mhd.trim_dwells(rest0, 0.01).shape == (1, 3)


# -- wrong frame, wrong units, malformed files ----------------------------------------------------
def test_wrong_frame_or_units_raise(shipped):
    paths = shipped.paths
    mhd.validate_demonstrations(paths)
    world = [se3.transform_points(vive.DEFAULT_T_WORLD_BASE, p) for p in paths]
    with pytest.raises(ValueError, match="not in the robot base frame.*VIVE world frame"):
        mhd.validate_demonstrations(world)
    with pytest.raises(ValueError, match="millimetres"):
        mhd.validate_demonstrations([1000.0 * p for p in paths])
    with pytest.raises(ValueError, match="not resampled"):
        mhd.validate_demonstrations([g for g in shipped.ground_truth])       # 30 Hz samples, not 0.02 m steps
    with pytest.raises(ValueError, match="base frame"):
        mhd.validate_demonstrations([p[::-1] for p in paths])                # hook to table: not this task
    with pytest.raises(ValueError, match=r"\(T, 3\)"):
        mhd.validate_demonstrations([paths[0][:, :2]])
    bad = paths[0].copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        mhd.validate_demonstrations([bad])
    with pytest.raises(ValueError, match="no demonstrations"):
        mhd.validate_demonstrations([])


def _arrays(path):
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


@pytest.mark.parametrize("change, match", [
    (lambda a: a.pop("paths_offsets"), "missing"),
    (lambda a: a.update(paths_flat=a["paths_flat"].astype(np.float32)), "float64"),
    (lambda a: a.update(paths_offsets=a["paths_offsets"][:-1]), "offsets"),
    (lambda a: a.update(paths_flat=1000.0 * a["paths_flat"]), "millimetres"),
    (lambda a: a.update(units=np.str_("mm")), "units"),
    (lambda a: a.update(T_world_base_estimated=2.0 * a["T_world_base_estimated"]), "T_world_base_estimated"),
    (lambda a: a.update(settings_json=np.str_("{\"n_posez\": 3}")), "settings"),
    (lambda a: a.update(format_version=np.int64(99)), "format_version"),
])
def test_malformed_artefact_raises(tmp_path, change, match):
    arrays = _arrays(mhd.ARTEFACT_PATH)
    change(arrays)
    path = tmp_path / "bad.npz"
    np.savez(path, **arrays)
    with pytest.raises(mhd.DemoArtefactError, match=match):
        mhd.load_artefact(path)


def test_unreadable_artefact_raises(tmp_path):
    with pytest.raises(mhd.DemoArtefactError, match="no such file"):
        mhd.load_artefact(tmp_path / "absent.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip file")
    with pytest.raises(mhd.DemoArtefactError, match="plain .npz"):
        mhd.load_artefact(tmp_path / "junk.npz")
    arrays = _arrays(mhd.ARTEFACT_PATH)
    arrays["paths_flat"] = np.array([object()], dtype=object)          # would need pickle to load
    np.savez(tmp_path / "pickle.npz", **arrays)
    with pytest.raises(mhd.DemoArtefactError, match="plain .npz"):
        mhd.load_artefact(tmp_path / "pickle.npz")


# -- the extension of chapter 09's synthetic expert ---------------------------------------------------
def test_expert_trajectories_approach_from_above():
    plain = vive.expert_trajectories(3, seed=5)
    same = vive.expert_trajectories(3, seed=5, approach_m=0.0)
    for a, b in zip(plain, same):
        np.testing.assert_array_equal(a.positions, b.positions)
    for e in vive.expert_trajectories(5, seed=5, approach_m=0.05, goal_sigma_m=0.0):
        np.testing.assert_allclose(e.positions[-1], G, atol=1e-9)
        speed = np.linalg.norm(np.diff(e.positions, axis=0), axis=1) * 30.0
        assert speed[-1] < 0.05 and speed[len(speed) // 2] > 0.3      # comes to rest on the hook
        horizontal = np.linalg.norm(e.positions[:, :2] - G[:2], axis=1)
        k = np.flatnonzero(horizontal > 0.002).max()
        assert e.positions[k, 2] - G[2] > 0.03                        # the last 3 cm straight down
    with pytest.raises(ValueError, match="approach_m"):
        vive.expert_trajectories(1, approach_m=-0.01)


def test_write_logs_replaces_files_and_removes_stale_ones(tmp_path):
    settings = mhd.with_settings(n_demos=2, n_poses=6)
    demos = mhd.ground_truth_demonstrations(settings, seed=1)
    logs = mhd.record_demonstrations(demos, settings, seed=2)
    session = mhd.calibration_session(settings, seed=3)
    (tmp_path / "demo_07.csv").write_text("old")
    written = mhd.write_logs(tmp_path, logs, session)
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == sorted(p.name for p in written) == [mhd.ROBOT_LOG, mhd.TRACKER_LOG, "demo_00.csv", "demo_01.csv"]
    assert len(vive.read_tracker_csv(tmp_path / mhd.ROBOT_LOG).timestamps) == 6


def test_the_task_data_file_follows_from_the_shipped_demonstrations():
    """meat_hook_task.json (the human starts and the N = 100 viapoints the env reads) is what the shipped
    demonstrations give: regenerate both with python -m benchmarks.make_meat_hook_demos."""
    import json

    from irl_course.robot.envs import meat_hook_task

    stored = json.loads(meat_hook_task.TASK_DATA_PATH.read_text(encoding="utf-8"))
    expected = meat_hook_task.task_data_from(mhd.load_demonstrations())
    for key in ("human_starts", "viapoints_100"):
        np.testing.assert_array_equal(np.array(stored[key]), np.array(expected[key]), err_msg=key)
    np.testing.assert_array_equal(meat_hook_task.viapoint_set(100),
                                  meat_hook_task.viapoint_set(100, demonstrations=mhd.load_demonstrations()))


def test_a_broken_task_data_file_is_named(tmp_path):
    from irl_course.robot.envs import meat_hook_task

    bad = tmp_path / "task.json"
    bad.write_text('{"human_starts": [[1, 2, 3]], "viapoints_100": []}')
    with pytest.raises(ValueError, match="human_starts"):
        meat_hook_task._task_data(str(bad))
    bad.write_text("not json")
    with pytest.raises(ValueError, match="not a meat-hook task file"):
        meat_hook_task._task_data(str(bad))

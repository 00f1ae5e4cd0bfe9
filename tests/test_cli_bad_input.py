"""Issue 21: realistic bad input to the `rlc` and `calibrate` commands gives one clear line and exit 2,
and a calibration that does not explain its own data is refused instead of written."""

import copy
import json
import warnings

import numpy as np
import pytest

from irl_course.__main__ import main
from irl_course.robot import calibrate_cli, calibration, rlc, se3, vive

CASE = json.loads(rlc.template_text())["use_cases"][0]


def _rlc(capsys, *argv):
    code = main(["rlc", *map(str, argv)])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def _file(tmp_path, name, content):
    path = tmp_path / name
    (path.write_bytes if isinstance(content, bytes) else path.write_text)(content)
    return path


def test_rlc_reads_a_bom_and_refuses_binary_files(tmp_path, capsys):
    code, out, _ = _rlc(capsys, "score", _file(tmp_path, "bom.json", "\ufeff" + json.dumps(CASE)))
    assert code == 0 and "1 of 1 use case(s) achievable" in out
    code, _, err = _rlc(capsys, "score", _file(tmp_path, "bin.json", b"\xff\xfe\x00\x01garbage"))
    assert code == 2 and "not a UTF-8 text file" in err and len(err.strip().splitlines()) == 1


def test_rlc_refuses_huge_integers_and_deep_nesting(tmp_path, capsys):
    case = copy.deepcopy(CASE)
    case["scores"]["reward"] = int("9" * 400)
    code, _, err = _rlc(capsys, "score", _file(tmp_path, "big.json", json.dumps(case)))
    assert code == 2 and "integer of 400 digits" in err
    code, _, err = _rlc(capsys, "score", _file(tmp_path, "deep.json", "[" * 100_000 + "]" * 100_000))
    assert code == 2 and "nested too deeply" in err


def test_huge_weights_give_the_same_score_not_nan(tmp_path, capsys):
    case = copy.deepcopy(CASE)
    case["weights"] = {k: 1e308 for k in case["weights"]}
    assert rlc.use_case_from_dict(case).score == pytest.approx(np.mean(list(case["scores"].values())))
    assert rlc.rlc_score([1, 2, 3, 4], [1e308] * 4) == pytest.approx(2.5)
    code, _, _ = _rlc(capsys, "score", _file(tmp_path, "w.json", json.dumps(case)))
    assert code == 0


def test_control_characters_in_names_are_refused(tmp_path, capsys):
    case = dict(CASE, name="evil\x1b[31mred")
    code, _, err = _rlc(capsys, "score", _file(tmp_path, "c.json", json.dumps(case)))
    assert code == 2 and "control characters" in err and "\x1b" not in err


def test_rlc_plot_output_paths_are_checked_first(tmp_path, capsys):
    src = _file(tmp_path, "mine.json", json.dumps(CASE))
    code, _, err = _rlc(capsys, "plot", src, "-o", tmp_path / "fig")          # said one path, wrote fig.png
    assert code == 2 and "ending in one of .png" in err and not (tmp_path / "fig.png").exists()
    code, _, err = _rlc(capsys, "plot", src, "-o", tmp_path / "nope" / "fig.png")
    assert code == 2 and "does not exist" in err
    code, _, err = _rlc(capsys, "plot", src, "-o", tmp_path / "fig.docx")
    assert code == 2 and "extension" in err
    code, out, _ = _rlc(capsys, "plot", src, "-o", tmp_path / "fig.PNG")
    assert code == 0 and (tmp_path / "fig.PNG").read_bytes()[:4] == b"\x89PNG"


def test_a_local_file_named_thesis_is_not_shadowed(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _file(tmp_path, "thesis", json.dumps(CASE))
    code, _, err = _rlc(capsys, "score", "thesis")
    assert code == 2 and "./thesis" in err
    code, out, _ = _rlc(capsys, "score", "./thesis")
    assert code == 0 and "1 of 1" in out


def test_many_use_cases_are_ranked_without_comparing_every_pair(tmp_path, capsys, monkeypatch):
    """`rlc rank` kept the left-out cases by `c not in ranked`: n^2 / 2 comparisons (20,000 cases: 83 s)."""
    n = 3_000
    cases = [dict(CASE, name=f"case {i}", scores={**CASE["scores"], "reward": 5 if i % 2 else 3}) for i in range(n)]
    path = _file(tmp_path, "many.json", json.dumps(cases))
    comparisons = []
    equal = rlc.UseCase.__eq__
    monkeypatch.setattr(rlc.UseCase, "__eq__", lambda a, b: comparisons.append(1) or equal(a, b))
    code, out, _ = _rlc(capsys, "rank", path)
    assert code == 0 and "left out" in out and len(comparisons) < n
    cases[-1]["name"] = "case 0"
    code, _, err = _rlc(capsys, "score", _file(tmp_path, "dupes.json", json.dumps(cases)))
    assert code == 2 and "repeated: 'case 0'" in err


# -- calibrate -------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def session():
    return vive.synthetic_session(8, seed=1)


def _logs(tmp_path, T_robot, T_tracker):
    t = np.arange(len(T_robot), dtype=float)
    return (str(vive.write_tracker_csv(tmp_path / "poses.csv", t, T_robot)),
            str(vive.write_tracker_csv(tmp_path / "tracker.csv", t, T_tracker)))


def _calibrate(capsys, *argv):
    code = calibrate_cli.main(list(map(str, argv)))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_calibrate_refuses_to_overwrite_its_input(tmp_path, capsys, session):
    poses, tracker = _logs(tmp_path, session.T_base_tool, session.T_world_tracker)
    before = (tmp_path / "poses.csv").read_bytes()
    for target in (poses, tracker):
        code, _, err = _calibrate(capsys, poses, tracker, "-o", target)
        assert code == 2 and ".json" in err                 # a .csv output is refused for its extension
    (tmp_path / "p.json").write_bytes(before)
    code, _, err = _calibrate(capsys, tmp_path / "p.json", tracker, "-o", tmp_path / "p.json")
    assert code == 2 and "destroy the input" in err
    assert (tmp_path / "p.json").read_bytes() == before


def test_calibrate_checks_the_output_path_before_the_work(tmp_path, capsys, session):
    poses, tracker = _logs(tmp_path, session.T_base_tool, session.T_world_tracker)
    code, _, err = _calibrate(capsys, poses, tracker, "-o", tmp_path / "missing" / "x.json")
    assert code == 2 and "does not exist" in err and len(err.strip().splitlines()) == 1
    code, _, err = _calibrate(capsys, poses, tracker, "-o", tmp_path / "x.yaml")
    assert code == 2 and "ending in .json" in err
    code, out, _ = _calibrate(capsys, poses, tracker, "-o", tmp_path / "x.json", "--rotation-noise-deg", "0.5")
    assert code == 0 and json.loads((tmp_path / "x.json").read_text())["n_poses"] == 8


def test_calibrate_reads_bom_and_refuses_binary_logs(tmp_path, capsys, session):
    poses, tracker = _logs(tmp_path, session.T_base_tool, session.T_world_tracker)
    bom = tmp_path / "bom.csv"
    bom.write_bytes(b"\xef\xbb\xbf" + (tmp_path / "tracker.csv").read_bytes())
    code, _, _ = _calibrate(capsys, poses, bom)
    assert code == 0
    binary = tmp_path / "bin.csv"
    binary.write_bytes(b"\x00\xff\xfe\x89PNG\r\n")
    code, _, err = _calibrate(capsys, poses, binary)
    assert code == 2 and "not a UTF-8 text file" in err
    nul = tmp_path / "nul.csv"
    nul.write_bytes(b"timestamp,x,y,z,qw,qx,qy,qz\n0,\x00,0,0,1,0,0,0\n")
    code, _, err = _calibrate(capsys, poses, nul)
    assert code == 2 and "nul.csv" in err


def _xyzw(T):
    xyz, q = se3.pose_to_xyz_quat(T)
    return se3.pose_from_xyz_quat(xyz, q[:, [1, 2, 3, 0]])


@pytest.mark.parametrize("mislabel", ["quaternion x,y,z,w", "inverted tracker poses"])
def test_calibrate_refuses_a_calibration_that_does_not_explain_its_data(tmp_path, capsys, session, mislabel):
    # before the fix: exit 0, residuals of 16-42 deg / 250-890 mm printed, the garbage X written with -o
    wrong = _xyzw(session.T_world_tracker) if mislabel.startswith("q") else se3.inverse(session.T_world_tracker)
    poses, tracker = _logs(tmp_path, session.T_base_tool, wrong)
    out = tmp_path / "x.json"
    code, _, err = _calibrate(capsys, poses, tracker, "-o", out)
    assert code == 2 and "does not explain its own data" in err and "qw,qx,qy,qz" in err and "inverted" in err
    assert not out.exists()
    code, _, _ = _calibrate(capsys, poses, tracker, "--max-residual-deg", "90", "--max-residual-mm", "1e5")
    assert code == 0                                        # the limits are the user's to set
    code, _, err = _calibrate(capsys, poses, tracker, "--max-residual-mm", "-1")
    assert code == 2 and "--max-residual-mm" in err


def test_valid_noisy_sessions_pass_the_default_limits():
    for seed in range(5):
        s = vive.synthetic_session(6, seed=seed, tracker=vive.ViveTracker(position_sigma_m=0.005, rotation_sigma_deg=1.0))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", calibration.CalibrationWarning)
            cal = calibration.calibrate(s.T_base_tool, s.T_world_tracker)
        calibration.check_residuals(cal.residuals)


def test_tsai_lenz_scales_to_hundreds_of_poses():
    """300 poses: 44,850 pairs. The full SVD asked for 135 GiB here; the thin one needs ~4 MB."""
    s = vive.synthetic_session(300, seed=0)
    A, B, _ = calibration.motion_pairs(s.T_base_tool, s.T_world_tracker)
    R = calibration.tsai_lenz_rotation(A, B)
    assert np.degrees(se3.rotation_distance(R, se3.rotation(s.X_true))) < 0.2


def test_a_non_utf8_stdout_gets_escapes_not_a_crash(tmp_path, monkeypatch, session):
    import io
    import sys

    case = dict(CASE, name="Fleisch am Haken: Rücken, 5 µm")
    path = _file(tmp_path, "ü.json", json.dumps(case))
    out = io.TextIOWrapper(io.BytesIO(), encoding="ascii")
    monkeypatch.setattr(sys, "stdout", out)
    assert main(["rlc", "score", str(path)]) == 0
    out.flush()
    assert b"R\\xfccken" in out.buffer.getvalue()
    poses, tracker = _logs(tmp_path, session.T_base_tool, session.T_world_tracker)
    assert calibrate_cli.main([poses, tracker, "-o", str(tmp_path / "é.json")]) == 0

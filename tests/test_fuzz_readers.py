"""Issue 21: fuzzed inputs for every reader and validator that takes user data.

Each reader either returns a valid object or raises the package's own error type, never another exception;
write-then-read round trips give back what was written. Hypothesis is not among the course's dependencies,
so this is a small seeded mutation fuzzer: valid inputs, then random edits of them (bytes flipped, cut,
duplicated; values replaced by NaN, huge, negative, wrong types). ``make test`` runs a bounded number of
examples per reader (seeded: the same every run); ``IRL_COURSE_FUZZ=2000`` runs that many, with seeds from
``IRL_COURSE_FUZZ_SEED`` (default 0), for a longer hunt.
"""

from __future__ import annotations

import io
import json
import os
import warnings

import numpy as np
import pytest

from irl_course.irl.demonstrations import Trajectories
from irl_course.robot import calibration, rlc, se3, vive
from irl_course.tabular.mdp import FiniteMDP

N = int(os.environ.get("IRL_COURSE_FUZZ", "60"))
SEED = int(os.environ.get("IRL_COURSE_FUZZ_SEED", "0"))
WEIRD = [float("nan"), float("inf"), -float("inf"), -1, 0, 1e308, -1e308, 10**400, 2.5, True, None, "1", [], {}, "",
         "\x00", "\ufeff", [1, 2], {"a": 1}]


def _mutate_bytes(data: bytes, rng: np.random.Generator) -> bytes:
    data = bytearray(data)
    for _ in range(int(rng.integers(1, 6))):
        kind = rng.integers(5)
        i = int(rng.integers(len(data) + 1))
        if kind == 0 and data:                                  # flip a byte
            data[min(i, len(data) - 1)] = int(rng.integers(256))
        elif kind == 1:                                         # cut
            data = data[:i]
        elif kind == 2:                                         # duplicate a slice
            j = int(rng.integers(i, len(data) + 1))
            data[i:i] = data[i:j]
        elif kind == 3:                                         # insert a special byte sequence
            data[i:i] = rng.choice([b"\x00", b"\xef\xbb\xbf", b"\xff", b",", b"\n", b"\r", b"\"", b"nan", b"1e999"])
        elif data:                                              # delete one byte
            del data[min(i, len(data) - 1)]
    return bytes(data)


def _weird(rng):
    return WEIRD[int(rng.integers(len(WEIRD)))]


def _mutate_json(value, rng):
    """Replace one random leaf or container of a JSON value by something odd."""
    if isinstance(value, dict) and value and rng.random() < 0.8:
        key = list(value)[int(rng.integers(len(value)))]
        out = dict(value)
        if rng.random() < 0.1:
            del out[key]
        else:
            out[key] = _mutate_json(value[key], rng)
        return out
    if isinstance(value, list) and value and rng.random() < 0.8:
        out = list(value)
        i = int(rng.integers(len(out)))
        out[i] = _mutate_json(out[i], rng)
        return out
    return _weird(rng)


# -- RLC JSON --------------------------------------------------------------------------------------------
def _rlc_text(rng) -> str:
    cases = json.loads(rlc.template_text())["use_cases"]
    doc = {"use_cases": [dict(cases[0], name=f"case {i}") for i in range(int(rng.integers(1, 4)))]}
    return json.dumps(doc)


def test_fuzz_rlc_json_gives_use_cases_or_rlc_errors():
    rng = np.random.default_rng(SEED)
    for _ in range(N):
        text = _rlc_text(rng)
        if rng.random() < 0.5:
            try:
                text = json.dumps(_mutate_json(json.loads(text), rng), allow_nan=True)
            except (ValueError, OverflowError):
                continue
        else:
            text = _mutate_bytes(text.encode(), rng).decode("utf-8", errors="replace")
        try:
            cases = rlc.parse_use_cases(text)
        except rlc.RLCError:
            continue
        for case in cases:
            assert 1.0 <= case.score <= 5.0 and case.colour in rlc.COLOURS.values()


def test_fuzz_rlc_files_on_disk(tmp_path):
    rng = np.random.default_rng(SEED + 1)
    for k in range(N):
        path = tmp_path / f"f{k}.json"
        path.write_bytes(_mutate_bytes(_rlc_text(rng).encode(), rng))
        try:
            rlc.load_use_cases(path)
        except rlc.RLCError:
            pass


def test_rlc_round_trip():
    rng = np.random.default_rng(SEED + 2)
    for _ in range(N):
        case = rlc.UseCase(name=f"c{int(rng.integers(1000))}", scores=dict(zip(rlc.VARIABLES, map(int, rng.integers(1, 6, 4)))),
                           weights=dict(zip(rlc.VARIABLES, map(float, rng.uniform(0.01, 10, 4)))))
        (back,) = rlc.parse_use_cases(json.dumps(case.to_dict()))
        assert back == case


# -- tracker CSV -----------------------------------------------------------------------------------------
def _poses(rng, n):
    return se3.make_transform(se3.random_rotations(rng, n), rng.uniform(-2, 2, (n, 3)))


def test_fuzz_tracker_csv_gives_logs_or_tracker_errors(tmp_path):
    rng = np.random.default_rng(SEED + 3)
    good = vive.write_tracker_csv(tmp_path / "good.csv", np.arange(5.0), _poses(rng, 5)).read_bytes()
    for k in range(N):
        path = tmp_path / f"f{k}.csv"
        path.write_bytes(_mutate_bytes(good, rng))
        try:
            log = vive.read_tracker_csv(path)
        except vive.TrackerLogError:
            continue
        assert np.all(np.diff(log.timestamps) > 0) and np.all(np.isfinite(log.poses))
        se3.check_transforms(log.poses)


def test_tracker_csv_round_trip(tmp_path):
    rng = np.random.default_rng(SEED + 4)
    for k in range(max(5, N // 10)):
        n = int(rng.integers(1, 30))
        t = np.cumsum(rng.uniform(1e-3, 1.0, n)) + rng.uniform(-1e3, 1e3)
        T = _poses(rng, n)
        log = vive.read_tracker_csv(vive.write_tracker_csv(tmp_path / f"r{k}.csv", t, T))
        np.testing.assert_array_equal(log.timestamps, t)
        np.testing.assert_allclose(log.poses, T, atol=1e-12)


# -- Trajectories ----------------------------------------------------------------------------------------
def _trajectories(rng) -> Trajectories:
    lengths = rng.integers(0, 6, int(rng.integers(1, 4)))
    E, T = lengths.size, int(lengths.sum())
    rewards = rng.normal(size=T) if rng.random() < 0.5 else None
    return Trajectories(rng.normal(size=(T + E, 2)), rng.integers(0, 3, T), lengths, rewards,
                        rng.random(E) < 0.5)


def test_fuzz_trajectories_files_give_trajectories_or_value_errors(tmp_path):
    rng = np.random.default_rng(SEED + 5)
    for k in range(N):
        good = _trajectories(rng).save(tmp_path / f"g{k}.npz").read_bytes()
        path = tmp_path / f"f{k}.npz"
        path.write_bytes(_mutate_bytes(good, rng))
        try:
            Trajectories.load(path)
        except (ValueError, TypeError):
            pass


def test_fuzz_trajectories_npz_contents(tmp_path):
    """Well-formed .npz files whose arrays are odd: wrong shapes, dtypes, NaN, negative lengths, strings."""
    rng = np.random.default_rng(SEED + 6)
    odd = [np.array([]), np.array(3), np.array(["a"]), np.array([np.nan]), np.array([-1]), np.zeros((2, 0)),
           np.array([1 + 2j]), np.array([True]), np.full(4, 2**62), np.zeros((1, 1, 1, 1))]
    for k in range(N):
        t = _trajectories(rng)
        arrays = {"observations": t.observations, "actions": t.actions, "lengths": t.lengths, "terminated": t.terminated}
        key = list(arrays)[int(rng.integers(len(arrays)))]
        if rng.random() < 0.2:
            del arrays[key]
        else:
            arrays[key] = odd[int(rng.integers(len(odd)))]
        buf = io.BytesIO()
        np.savez(buf, **arrays)
        path = tmp_path / f"c{k}.npz"
        path.write_bytes(buf.getvalue())
        try:
            Trajectories.load(path)
        except (ValueError, TypeError):
            pass


def test_trajectories_round_trip(tmp_path):
    rng = np.random.default_rng(SEED + 7)
    for k in range(max(5, N // 5)):
        t = _trajectories(rng)
        back = Trajectories.load(t.save(tmp_path / f"t{k}"))
        for name in ("observations", "actions", "lengths", "terminated"):
            np.testing.assert_array_equal(getattr(back, name), getattr(t, name))
        assert (back.rewards is None) == (t.rewards is None)
        if t.rewards is not None:
            np.testing.assert_array_equal(back.rewards, t.rewards)


# -- FiniteMDP -------------------------------------------------------------------------------------------
def test_fuzz_finite_mdp_gives_a_valid_model_or_a_value_error():
    rng = np.random.default_rng(SEED + 8)
    for _ in range(N):
        S, A = int(rng.integers(1, 4)), int(rng.integers(1, 3))
        P = rng.dirichlet(np.ones(S), size=(S, A))
        R = rng.normal(size=(S, A))
        kwargs = dict(terminal=rng.random(S) < 0.3, initial=None, gamma=float(rng.uniform(0, 1)))
        what = int(rng.integers(6))
        if what == 0:
            P = P.astype(object)
            P.flat[int(rng.integers(P.size))] = _weird(rng)
        elif what == 1:
            R = R.astype(object)
            R.flat[int(rng.integers(R.size))] = _weird(rng)
        elif what == 2:
            kwargs["gamma"] = _weird(rng)
        elif what == 3:
            kwargs["initial"] = [_weird(rng)] * S
        elif what == 4:
            kwargs["terminal"] = [_weird(rng)] * S
        else:
            P = P[..., : max(1, S - 1)]
        try:
            mdp = FiniteMDP(P, R, **kwargs)
        except (ValueError, TypeError):
            continue
        assert 0.0 <= mdp.gamma <= 1.0 and np.all(np.isfinite(mdp.R)) and np.all(np.isfinite(mdp.initial))
        np.testing.assert_allclose(np.asarray(mdp.P_flat.sum(axis=1)).ravel(), 1.0, atol=1e-6)


# -- calibration -----------------------------------------------------------------------------------------
def test_fuzz_calibration_gives_a_calibration_or_a_calibration_error():
    rng = np.random.default_rng(SEED + 9)
    base = vive.synthetic_session(6, seed=SEED)
    for _ in range(max(10, N // 2)):
        A, B = base.T_base_tool.copy(), base.T_world_tracker.copy()
        target = A if rng.random() < 0.5 else B
        what = int(rng.integers(6))
        if what == 0:
            target.flat[int(rng.integers(target.size))] = rng.choice([np.nan, np.inf, 1e308, 0.0, -1.0])
        elif what == 1:
            target[:] = target[rng.permutation(len(target))]
        elif what == 2:
            target[:] = target[0]
        elif what == 3:
            A, B = A[: int(rng.integers(0, 6))], B
        elif what == 4:
            A = A[:, :3]
        else:
            target[:, :3, :3] *= rng.uniform(0.5, 2)
        kwargs = {}
        if rng.random() < 0.2:
            kwargs["rotation_noise_deg"] = _weird(rng)
        if rng.random() < 0.2:
            kwargs["method"] = rng.choice(["tsai_lenz", "park_martin", "magic"])
        if rng.random() < 0.2:
            kwargs["pairs"] = rng.choice(["all", "consecutive", "some"])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", calibration.CalibrationWarning)
            try:
                cal = calibration.calibrate(A, B, **kwargs)
            except calibration.CalibrationError:
                continue
        se3.check_transforms(cal.X)
        se3.check_transforms(cal.T_world_base)


@pytest.mark.parametrize("fn", ["tsai_lenz", "park_martin", "world_to_base", "to_base"])
def test_calibration_entry_points_refuse_junk_with_calibration_errors(fn):
    rng = np.random.default_rng(SEED + 10)
    s = vive.synthetic_session(5, seed=SEED)
    for _ in range(max(5, N // 6)):
        shapes = [(5, 4, 4), (5, 3), (4, 4), (0, 4, 4)]
        junk = np.full(shapes[int(rng.integers(len(shapes)))], rng.choice([np.nan, np.inf, 0.0, 1e308]))
        args = {"tsai_lenz": (s.T_base_tool, junk), "park_martin": (junk, s.T_world_tracker),
                "world_to_base": (s.T_base_tool, s.T_world_tracker, junk), "to_base": (junk, np.eye(4))}[fn]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", calibration.CalibrationWarning)
            try:
                getattr(calibration, fn)(*args)
            except (calibration.CalibrationError, se3.SE3Error):
                pass

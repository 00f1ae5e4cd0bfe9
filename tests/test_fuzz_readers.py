"""Issue 21: property-based tests (Hypothesis) for every reader and validator that takes user data.

Readers: RLC JSON (text, files, and the ``UseCase`` record itself), tracker CSV (``read_tracker_csv`` and
``write_tracker_csv``), ``Trajectories.load`` and its ``.npz`` contents, ``FiniteMDP`` construction, and the
calibration entry points (``calibrate``, ``tsai_lenz``, ``park_martin``, ``world_to_base``, ``to_base`` and
the ``calibrate`` command line). Properties:

* each reader returns a valid object or raises the package's own error type (``RLCError``,
  ``TrackerLogError``, ``CalibrationError`` / ``SE3Error``; ``ValueError`` for ``FiniteMDP``;
  ``ValueError`` / ``TypeError`` for ``Trajectories``), never another exception;
* write-then-read round trips give back what was written;
* inputs are valid files mutated byte by byte (bytes flipped, cut, duplicated, deleted, special bytes
  inserted), valid JSON documents with one value replaced (NaN, inf, 10**400, wrong types, ...), random
  JSON (``st.recursive``), random text and bytes, and arrays of any dtype and shape.

Run length, by Hypothesis profile:

* ``ci`` (the default, what ``make test`` runs): a bounded number of examples per test, derandomised
  (the same examples on every machine and every run), no example database, no deadline;
* ``long``: many more examples, random (a new hunt each run). Select it with ``IRL_COURSE_FUZZ=1``
  (or ``IRL_COURSE_FUZZ=N`` for N examples per test, default 2000) or ``HYPOTHESIS_PROFILE=long``, e.g.
  ``IRL_COURSE_FUZZ=5000 pytest tests/test_fuzz_readers.py``; ``--hypothesis-seed=N`` replays a hunt, and a
  failure prints the ``@reproduce_failure`` blob that replays it exactly.

The bugs found so far are kept as plain regression tests at the end of each section.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import warnings

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as npst

from irl_course.irl.demonstrations import Trajectories
from irl_course.robot import calibrate_cli, calibration, rlc, se3, vive
from irl_course.tabular.mdp import FiniteMDP

# -- profiles -----------------------------------------------------------------------------------------
_SUPPRESS = [HealthCheck.function_scoped_fixture, HealthCheck.too_slow, HealthCheck.data_too_large,
             HealthCheck.filter_too_much]   # tmp_path is reused (files are overwritten per example)
settings.register_profile("ci", max_examples=25, deadline=None, derandomize=True, database=None,
                          suppress_health_check=_SUPPRESS, print_blob=True)
_fuzz = os.environ.get("IRL_COURSE_FUZZ", "")
_long_n = int(_fuzz) if _fuzz.isdigit() and int(_fuzz) > 1 else 2000
settings.register_profile("long", max_examples=_long_n, deadline=None, derandomize=False, database=None,
                          suppress_health_check=_SUPPRESS, print_blob=True)
PROFILE = os.environ.get("HYPOTHESIS_PROFILE") or ("long" if _fuzz and _fuzz != "0" else "ci")
FUZZ = settings.get_profile(PROFILE)               # applied per test: the global profile is left alone
SLOW = settings(FUZZ, max_examples=max(10, FUZZ.max_examples // 2))   # calibration and npz tests


# -- shared strategies ----------------------------------------------------------------------------------
BIG_INTS = st.sampled_from([10**400, -10**400, 2**63, 2**64 + 1, -2**63 - 1])
ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True)
WEIRD_JSON_LEAF = st.one_of(st.none(), st.booleans(), st.integers(), BIG_INTS, ANY_FLOAT,
                            st.text(max_size=12), st.sampled_from(["", "\x00", "\ufeff", "1", "\ud800", "NaN"]))
JSON = st.recursive(WEIRD_JSON_LEAF,
                    lambda kids: st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=8), kids, max_size=4),
                    max_leaves=20)
WEIRD_PY = st.one_of(WEIRD_JSON_LEAF, JSON, st.fractions(), st.decimals(), st.complex_numbers(),
                     st.floats().map(np.float64), st.integers(-5, 5).map(np.int64), st.just(np.bool_(True)),
                     st.tuples(st.integers(), st.integers()), st.frozensets(st.integers(), max_size=3),
                     st.binary(max_size=4))
SPECIAL_BYTES = [b"\x00", b"\xef\xbb\xbf", b"\xff", b",", b"\n", b"\r", b"\"", b"nan", b"1e999", b"-", b"{", b"]",
                 b"\\u0000", b"\xc3", b"\r\n", b" "]


def _mutate_bytes(draw, data: bytes, max_edits: int = 5) -> bytes:
    """1..max_edits random edits of ``data``: flip, cut, duplicate a slice, insert a special sequence, delete."""
    data = bytearray(data)
    for _ in range(draw(st.integers(1, max_edits))):
        kind = draw(st.sampled_from(["flip", "cut", "dup", "insert", "delete"]))
        i = draw(st.integers(0, len(data)))
        if kind == "flip" and data:
            data[min(i, len(data) - 1)] = draw(st.integers(0, 255))
        elif kind == "cut":
            data = data[:i]
        elif kind == "dup":
            j = draw(st.integers(i, len(data)))
            data[i:i] = data[i:j]
        elif kind == "insert":
            data[i:i] = draw(st.sampled_from(SPECIAL_BYTES) | st.binary(min_size=1, max_size=4))
        elif data:
            del data[min(i, len(data) - 1)]
    return bytes(data)


def _mutate_json(draw, value):
    """Replace (or delete) one random leaf or container of a JSON value by something odd."""
    if isinstance(value, dict) and value and draw(st.integers(0, 9)) < 8:
        key = draw(st.sampled_from(sorted(value)))
        out = dict(value)
        if draw(st.integers(0, 9)) == 0:
            del out[key]
        else:
            out[key] = _mutate_json(draw, value[key])
        return out
    if isinstance(value, list) and value and draw(st.integers(0, 9)) < 8:
        out = list(value)
        i = draw(st.integers(0, len(out) - 1))
        out[i] = _mutate_json(draw, out[i])
        return out
    return draw(JSON)


# -- RLC JSON -----------------------------------------------------------------------------------------------
_TEMPLATE_CASE = json.loads(rlc.template_text())["use_cases"][0]


@st.composite
def rlc_documents(draw) -> dict:
    """A valid RLC file: 1-3 copies of the template's use case under different names."""
    n = draw(st.integers(1, 3))
    return {"use_cases": [dict(_TEMPLATE_CASE, name=f"case {i}") for i in range(n)]}


@st.composite
def rlc_texts(draw) -> str:
    doc = draw(rlc_documents())
    how = draw(st.sampled_from(["json", "bytes", "random_json", "text"]))
    if how == "json":
        return json.dumps(_mutate_json(draw, doc), allow_nan=True)
    if how == "bytes":
        return _mutate_bytes(draw, json.dumps(doc).encode()).decode("utf-8", errors="replace")
    if how == "random_json":
        return json.dumps(draw(JSON), allow_nan=True)
    return draw(st.text())


def _check_use_cases(cases) -> None:
    assert cases and len({c.name for c in cases}) == len(cases)
    for case in cases:
        assert 1.0 <= case.score <= 5.0 and case.colour in rlc.COLOURS.values()
        assert all(isinstance(v, int) and 1 <= v <= 5 for v in case.scores.values())
        assert all(np.isfinite(v) and v >= 0 for v in case.weights.values()) and sum(case.weights.values()) > 0


@FUZZ
@given(text=rlc_texts())
def test_fuzz_rlc_json_gives_use_cases_or_rlc_errors(text):
    try:
        cases = rlc.parse_use_cases(text)
    except rlc.RLCError:
        return
    _check_use_cases(cases)


@st.composite
def rlc_files(draw) -> bytes:
    base = draw(rlc_documents().map(lambda d: json.dumps(d).encode()) | st.binary(max_size=200))
    return _mutate_bytes(draw, base) if draw(st.booleans()) else base


@FUZZ
@given(data=rlc_files())
def test_fuzz_rlc_files_on_disk(tmp_path, data):
    path = tmp_path / "f.json"
    path.write_bytes(data)
    try:
        cases = rlc.load_use_cases(path)
    except rlc.RLCError:
        return
    _check_use_cases(cases)


_FIELDS = rlc._REQUIRED + rlc._OPTIONAL


@FUZZ
@given(field=st.sampled_from(_FIELDS + ("scores.reward", "weights.actions")), value=WEIRD_PY)
def test_fuzz_use_case_record_gives_a_use_case_or_an_rlc_error(field, value):
    """The record itself, as a notebook builds it: any Python value (Fraction, Decimal, numpy scalars, ...)."""
    fields = {k: v for k, v in _TEMPLATE_CASE.items() if k in _FIELDS}
    if "." in field:
        outer, inner = field.split(".")
        fields[outer] = dict(fields[outer], **{inner: value})
    else:
        fields[field] = value
    try:
        case = rlc.UseCase(**fields)
    except rlc.RLCError:
        return
    _check_use_cases([case])


NAMES = st.text(min_size=1, max_size=20)
STRINGS = st.text(max_size=20)


@st.composite
def use_cases(draw) -> rlc.UseCase:
    weights = draw(st.lists(st.floats(0, 1e6, allow_nan=False) | st.integers(0, 10**6), min_size=4, max_size=4))
    assume(sum(weights) > 0)
    fields = dict(name=draw(NAMES), scores=dict(zip(rlc.VARIABLES, draw(st.lists(st.integers(1, 5), min_size=4, max_size=4)))),
                  weights=dict(zip(rlc.VARIABLES, weights)), title=draw(STRINGS), company=draw(STRINGS),
                  description=draw(STRINGS), actions=draw(st.lists(STRINGS, max_size=3)),
                  states=draw(st.lists(STRINGS, max_size=3)), reward_ideas=draw(st.lists(STRINGS, max_size=3)),
                  source=draw(STRINGS), printed_score=draw(st.none() | st.floats(1, 5)))
    try:
        return rlc.UseCase(**fields)
    except rlc.RLCError:      # a name of blanks or control characters: refused, not a round-trip case
        assume(False)


@FUZZ
@given(cases=st.lists(use_cases(), min_size=1, max_size=3, unique_by=lambda c: c.name))
def test_rlc_round_trip(tmp_path, cases):
    text = json.dumps({"use_cases": [c.to_dict() for c in cases]})
    assert rlc.parse_use_cases(text) == cases
    path = tmp_path / "round.json"
    path.write_text(text, encoding="utf-8")
    assert rlc.load_use_cases(path) == cases
    (back,) = rlc.parse_use_cases(json.dumps(cases[0].to_dict()))      # a bare object is one use case
    assert back == cases[0]


@pytest.mark.parametrize("field, value", [
    ("weights.reward", 10**400),        # OverflowError in math.isfinite (fixed in 3672435)
    ("printed_score", 10**400),         # the same
    ("scores.reward", 10**400),         # a 400-digit score
    ("actions", 5),                      # a number as a list field: TypeError (fixed in 3672435)
    ("states", 2.5),
    ("reward_ideas", None),
], ids=["weight-10**400", "printed_score-10**400", "score-10**400", "actions-5", "states-2.5", "reward_ideas-None"])
def test_rlc_regressions_are_rlc_errors(field, value):
    doc = dict(_TEMPLATE_CASE)
    if "." in field:
        outer, inner = field.split(".")
        doc[outer] = dict(doc[outer], **{inner: value})
    else:
        doc[field] = value
    with pytest.raises(rlc.RLCError):
        rlc.parse_use_cases(json.dumps(doc))


# -- tracker CSV ----------------------------------------------------------------------------------------
def _poses(rng, n):
    return se3.make_transform(se3.random_rotations(rng, n), rng.uniform(-2, 2, (n, 3)))


_GOOD_CSV = io.StringIO()
_w = csv.writer(_GOOD_CSV)
_w.writerow(vive.CSV_COLUMNS)
for _t, _p, _q in zip(np.arange(5.0), *se3.pose_to_xyz_quat(_poses(np.random.default_rng(0), 5))):
    _w.writerow([repr(float(v)) for v in (_t, *_p, *_q)])
GOOD_CSV = _GOOD_CSV.getvalue().encode()
CELLS = st.one_of(ANY_FLOAT.map(repr), st.integers().map(str), st.text(max_size=8),
                  st.sampled_from(["", " ", "nan", "inf", "-inf", "1e999", "1_0", "0x1", "\x00", "1,5", "\ufeff1"]))


@st.composite
def tracker_files(draw) -> bytes:
    how = draw(st.sampled_from(["mutated", "cells", "binary"]))
    if how == "mutated":
        return _mutate_bytes(draw, GOOD_CSV)
    if how == "binary":
        return draw(st.binary(max_size=300))
    rows = draw(st.lists(st.lists(CELLS, min_size=0, max_size=10), max_size=6))
    if draw(st.booleans()):
        rows = [list(vive.CSV_COLUMNS)] + rows
    buf = io.StringIO()
    csv.writer(buf).writerows(rows)
    return buf.getvalue().encode("utf-8", errors="surrogatepass")


def _check_log(log) -> None:
    assert log.timestamps.ndim == 1 and log.poses.shape == (log.timestamps.size, 4, 4) and log.timestamps.size >= 1
    assert np.all(np.diff(log.timestamps) > 0) and np.all(np.isfinite(log.poses))
    se3.check_transforms(log.poses)


@FUZZ
@given(data=tracker_files())
def test_fuzz_tracker_csv_gives_logs_or_tracker_errors(tmp_path, data):
    path = tmp_path / "f.csv"
    path.write_bytes(data)
    try:
        log = vive.read_tracker_csv(path)
    except vive.TrackerLogError:
        return
    _check_log(log)


UNIT_QUATS = (st.lists(st.floats(-1, 1, allow_nan=False), min_size=4, max_size=4)
              .map(np.array).filter(lambda q: np.linalg.norm(q) > 1e-3).map(lambda q: q / np.linalg.norm(q)))


@st.composite
def tracker_logs(draw):
    t = np.array(sorted(draw(st.lists(st.floats(-1e9, 1e9, allow_nan=False), min_size=1, max_size=20, unique=True))))
    n = t.size
    q = np.array([draw(UNIT_QUATS) for _ in range(n)])
    xyz = np.array(draw(st.lists(st.lists(st.floats(-10, 10), min_size=3, max_size=3), min_size=n, max_size=n)))
    return t, se3.pose_from_xyz_quat(xyz, q)


@FUZZ
@given(log=tracker_logs())
def test_tracker_csv_round_trip(tmp_path, log):
    t, T = log
    back = vive.read_tracker_csv(vive.write_tracker_csv(tmp_path / "r.csv", t, T))
    np.testing.assert_array_equal(back.timestamps, t)
    np.testing.assert_allclose(back.poses, T, atol=1e-12)


@FUZZ
@given(t=st.lists(ANY_FLOAT, min_size=0, max_size=6), xyz=npst.arrays(float, (6, 3), elements=ANY_FLOAT),
       n=st.integers(0, 6))
def test_written_tracker_logs_can_be_read_back(tmp_path, t, xyz, n):
    """write_tracker_csv refuses (TrackerLogError / SE3Error) what read_tracker_csv would refuse."""
    poses = se3.make_transform(se3.random_rotations(np.random.default_rng(0), 6), xyz)[:n]
    try:
        path = vive.write_tracker_csv(tmp_path / "w.csv", t, poses)
    except (vive.TrackerLogError, se3.SE3Error):
        return
    back = vive.read_tracker_csv(path)
    np.testing.assert_array_equal(back.timestamps, np.asarray(t, dtype=float))
    np.testing.assert_allclose(back.poses, poses, atol=1e-9)


def test_an_empty_tracker_log_is_refused_on_writing(tmp_path):
    """Found by Hypothesis: write_tracker_csv wrote a header-only file, which read_tracker_csv refuses."""
    with pytest.raises(vive.TrackerLogError):
        vive.write_tracker_csv(tmp_path / "empty.csv", [], np.zeros((0, 4, 4)))
    assert not (tmp_path / "empty.csv").exists()


# -- Trajectories ---------------------------------------------------------------------------------------
@st.composite
def trajectories(draw) -> Trajectories:
    lengths = np.array(draw(st.lists(st.integers(0, 5), min_size=1, max_size=3)), dtype=np.int64)
    E, T = lengths.size, int(lengths.sum())
    obs_dtype = draw(st.sampled_from([np.float64, np.float32, np.int64, np.uint8, np.bool_]))
    obs_shape = (T + E,) + draw(st.sampled_from([(), (2,), (2, 3)]))
    finite = st.floats(-1e6, 1e6, allow_nan=False, width=32)
    obs = draw(npst.arrays(obs_dtype, obs_shape, elements=finite if np.dtype(obs_dtype).kind == "f" else None))
    act_dtype = draw(st.sampled_from([np.int64, np.float64]))
    act = draw(npst.arrays(act_dtype, (T,) + draw(st.sampled_from([(), (3,)])),
                           elements=finite if act_dtype is np.float64 else None))
    rewards = draw(st.none() | npst.arrays(np.float64, (T,), elements=st.floats(allow_nan=False, allow_infinity=False)))
    terminated = draw(st.none() | npst.arrays(np.bool_, (E,)))
    return Trajectories(obs, act, lengths, rewards, terminated)


def _check_trajectories(t: Trajectories) -> None:
    E, T = t.n_episodes, t.n_steps
    assert E >= 1 and np.all(t.lengths >= 0) and t.observations.shape[0] == T + E and t.actions.shape[0] == T
    assert t.terminated.shape == (E,) and t.terminated.dtype == bool
    for arr in (t.observations, t.actions) + (() if t.rewards is None else (t.rewards,)):
        assert arr.dtype.kind in "biuf" and (arr.dtype.kind != "f" or np.all(np.isfinite(arr)))


def _assert_same(back: Trajectories, t: Trajectories) -> None:
    for name in ("observations", "actions", "lengths", "terminated"):
        a, b = getattr(back, name), getattr(t, name)
        assert a.dtype == b.dtype and a.shape == b.shape
        np.testing.assert_array_equal(a, b)
    assert (back.rewards is None) == (t.rewards is None)
    if t.rewards is not None:
        np.testing.assert_array_equal(back.rewards, t.rewards)


@FUZZ
@given(t=trajectories())
def test_trajectories_round_trip(tmp_path, t):
    _assert_same(Trajectories.load(t.save(tmp_path / "t")), t)


@SLOW
@given(t=trajectories(), data=st.data())
def test_fuzz_trajectories_files_give_trajectories_or_value_errors(tmp_path, t, data):
    good = t.save(tmp_path / "g.npz").read_bytes()
    path = tmp_path / "f.npz"
    path.write_bytes(data.draw(st.composite(lambda draw: _mutate_bytes(draw, good))()))
    try:
        back = Trajectories.load(path)
    except (ValueError, TypeError):
        return
    _check_trajectories(back)


ODD_ARRAYS = npst.arrays(
    dtype=st.one_of(npst.scalar_dtypes(), npst.unicode_string_dtypes(max_len=3), npst.byte_string_dtypes(max_len=3)),
    shape=npst.array_shapes(min_dims=0, max_dims=4, min_side=0, max_side=4))
ODD_EXAMPLES = st.sampled_from([np.array([]), np.array(3), np.array(["a"]), np.array([np.nan]), np.array([-1]),
                                np.zeros((2, 0)), np.array([1 + 2j]), np.array([True]), np.full(4, 2**62),
                                np.zeros((1, 1, 1, 1))])


@SLOW
@given(t=trajectories(), key=st.sampled_from(["observations", "actions", "lengths", "rewards", "terminated"]),
       how=st.sampled_from(["drop", "replace", "cast"]), odd=ODD_ARRAYS | ODD_EXAMPLES,
       cast=st.sampled_from(["c16", "M8[D]", "m8[s]", "U3", "S2", "f2", "i1", "u8", "?"]), extra=st.booleans())
def test_fuzz_trajectories_npz_contents(tmp_path, t, key, how, odd, cast, extra):
    """Well-formed .npz files with odd arrays (any dtype and shape, NaN, negative lengths, strings, dates):
    refused with ValueError / TypeError, or read back unchanged (no silent conversion)."""
    arrays = {"observations": t.observations, "actions": t.actions, "lengths": t.lengths,
              "terminated": t.terminated}
    if t.rewards is not None:
        arrays["rewards"] = t.rewards
    if how == "drop":
        arrays.pop(key, None)
    elif how == "replace":
        arrays[key] = odd
    elif key in arrays:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                arrays[key] = arrays[key].astype(cast)
            except (ValueError, TypeError, OverflowError):
                arrays[key] = odd
    if extra:
        arrays["unknown"] = odd
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    path = tmp_path / "c.npz"
    path.write_bytes(buf.getvalue())
    try:
        back = Trajectories.load(path)
    except (ValueError, TypeError):
        return
    _check_trajectories(back)
    for name in ("observations", "actions", "rewards", "lengths", "terminated"):   # what the file held, unchanged
        if name in arrays:
            try:
                same = bool(np.array_equal(getattr(back, name), arrays[name]))
            except TypeError:       # e.g. float against datetime64: not comparable, so not the same
                same = False
            assert same, f"{name} {arrays[name].dtype} {arrays[name]!r} was read as {getattr(back, name)!r}"


@pytest.mark.parametrize("rewards", [np.array([1 + 2j]), np.array(["2020-01-01"], dtype="M8[D]"),
                                     np.array([5], dtype="m8[s]"), np.array(["1.5"])], ids=["complex", "date", "duration", "text"])
def test_trajectories_refuse_rewards_that_are_not_real_numbers(tmp_path, rewards):
    """Found by review of the npz property: such rewards were converted silently (imaginary part dropped, a date
    read as days since 1970, text parsed)."""
    np.savez(tmp_path / "r.npz", observations=np.zeros((2, 1)), actions=np.zeros(1), lengths=np.array([1]),
             rewards=rewards)
    with pytest.raises(TypeError, match="rewards must be real numbers"):
        Trajectories.load(tmp_path / "r.npz")


# -- FiniteMDP ------------------------------------------------------------------------------------------
MDP_WEIRD = st.one_of(ANY_FLOAT, BIG_INTS, st.integers(), st.none(), st.text(max_size=3), st.booleans(),
                      st.lists(st.integers(), max_size=2), st.dictionaries(st.text(max_size=1), st.integers(), max_size=1),
                      st.complex_numbers(), st.fractions(), st.decimals())


@st.composite
def mdp_arguments(draw):
    S, A = draw(st.integers(1, 3)), draw(st.integers(1, 2))
    weights = draw(npst.arrays(float, (S, A, S), elements=st.floats(0.01, 1.0)))
    P = weights / weights.sum(axis=-1, keepdims=True)
    R = draw(npst.arrays(float, (S, A), elements=st.floats(-1e6, 1e6)))
    kwargs = dict(gamma=draw(st.floats(0, 1)), terminal=draw(st.none() | npst.arrays(np.bool_, (S,))), initial=None)
    what = draw(st.sampled_from(["P", "R", "gamma", "initial", "terminal", "shape", "grid_shape", "sparse", "none"]))
    if what in ("P", "R"):
        arr = (P if what == "P" else R).astype(object)
        arr.flat[draw(st.integers(0, arr.size - 1))] = draw(MDP_WEIRD)
        P, R = (arr, R) if what == "P" else (P, arr)
    elif what == "gamma":
        kwargs["gamma"] = draw(MDP_WEIRD)
    elif what == "initial":
        kwargs["initial"] = draw(st.lists(MDP_WEIRD | st.floats(0, 1), min_size=S, max_size=S) | MDP_WEIRD)
    elif what == "terminal":
        kwargs["terminal"] = draw(st.lists(MDP_WEIRD, min_size=S, max_size=S) | MDP_WEIRD)
    elif what == "shape":
        P = P[..., : max(1, S - 1)] if draw(st.booleans()) else P[:, :, None]
    elif what == "grid_shape":
        kwargs["grid_shape"] = draw(st.tuples(MDP_WEIRD, MDP_WEIRD) | st.tuples(st.integers(-3, 3), st.integers(-3, 3))
                                    | MDP_WEIRD)
    elif what == "sparse":
        flat = P.reshape(S * A, S).copy()
        flat.flat[draw(st.integers(0, flat.size - 1))] = draw(ANY_FLOAT)
        P = sp.csr_array(flat)
    return P, R, kwargs


@FUZZ
@given(args=mdp_arguments())
def test_fuzz_finite_mdp_gives_a_valid_model_or_a_value_error(args):
    P, R, kwargs = args
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            mdp = FiniteMDP(P, R, **kwargs)
        except ValueError:
            return
    S, A = mdp.R.shape
    assert 0.0 <= mdp.gamma <= 1.0 and np.all(np.isfinite(mdp.R)) and np.all(np.isfinite(mdp.initial))
    assert mdp.R.dtype == float and mdp.terminal.shape == (S,) and mdp.terminal.dtype == bool
    np.testing.assert_allclose(np.asarray(mdp.P_flat.sum(axis=1)).ravel(), 1.0, atol=1e-6)
    assert abs(mdp.initial.sum() - 1.0) <= 1e-6 and np.all(mdp.initial >= -1e-6)
    if mdp.grid_shape is not None:
        assert all(isinstance(k, int) and k >= 1 for k in mdp.grid_shape) and np.prod(mdp.grid_shape) == S
    for name, given_arr in (("P", P), ("R", R)):   # no silent coercion: an imaginary part is not dropped
        if not sp.issparse(given_arr):
            assert not any(isinstance(x, complex | np.complexfloating) and x.imag != 0
                           for x in np.asarray(given_arr, dtype=object).flat), f"{name} had an imaginary part"


@pytest.mark.parametrize("grid_shape", [(float("inf"), 1), 2.0, "21", (2.7, 1), (True, 2), (2, 1, 1)],
                         ids=["inf", "float", "text", "fraction", "bool", "three"])
def test_finite_mdp_refuses_a_grid_shape_that_is_not_two_integers(grid_shape):
    """Found by Hypothesis (long profile): (inf, 1) was an OverflowError, 2.0 a TypeError; "21" became (2, 1)
    and 2.7 was truncated to 2."""
    with pytest.raises(ValueError, match="grid_shape"):
        FiniteMDP(np.full((2, 1, 2), 0.5), np.zeros((2, 1)), 0.9, grid_shape=grid_shape)
    assert FiniteMDP(np.full((2, 1, 2), 0.5), np.zeros((2, 1)), 0.9, grid_shape=(np.int64(2), 1)).grid_shape == (2, 1)


def test_finite_mdp_refuses_complex_probabilities_and_rewards():
    """Found by review of the MDP property: an imaginary part was dropped with only a ComplexWarning."""
    P, R = np.full((2, 1, 2), 0.5), np.zeros((2, 1))
    with pytest.raises(ValueError, match="P must be an array of numbers"):
        FiniteMDP(P + 0.1j, R, 0.9)
    with pytest.raises(ValueError, match="R must be an array of numbers"):
        FiniteMDP(P, R + 1j, 0.9)


# -- calibration ----------------------------------------------------------------------------------------
SESSION = vive.synthetic_session(6, seed=0)
JUNK_VALUES = [np.nan, np.inf, -np.inf, 1e308, 0.0, -1.0]


@st.composite
def calibration_inputs(draw):
    A, B = SESSION.T_base_tool.copy(), SESSION.T_world_tracker.copy()
    which = draw(st.sampled_from(["A", "B"]))
    target = A if which == "A" else B
    what = draw(st.sampled_from(["element", "permute", "constant", "truncate", "columns", "scale", "list", "none"]))
    if what == "element":
        target.flat[draw(st.integers(0, target.size - 1))] = draw(st.sampled_from(JUNK_VALUES) | ANY_FLOAT)
    elif what == "permute":
        target[:] = target[draw(st.permutations(range(len(target))))]
    elif what == "constant":
        target[:] = target[0]
    elif what == "truncate":
        A = A[: draw(st.integers(0, 5))]
    elif what == "columns":
        A = A[:, :3]
    elif what == "scale":
        target[:, :3, :3] *= draw(st.floats(0.5, 2.0))
    elif what == "list":                      # nested Python lists, as a notebook may pass them
        target = target.tolist()
        target[draw(st.integers(0, 5))][draw(st.integers(0, 3))][3] = draw(MDP_WEIRD)
        A, B = (target, B) if which == "A" else (A, target)
    kwargs = {}
    if draw(st.integers(0, 4)) == 0:
        kwargs["rotation_noise_deg"] = draw(MDP_WEIRD)
    if draw(st.integers(0, 4)) == 0:
        kwargs["method"] = draw(st.sampled_from(["tsai_lenz", "park_martin", "magic"]) | MDP_WEIRD)
    if draw(st.integers(0, 4)) == 0:
        kwargs["pairs"] = draw(st.sampled_from(["all", "consecutive", "some"]) | MDP_WEIRD)
    return A, B, kwargs


@SLOW
@given(args=calibration_inputs())
def test_fuzz_calibration_gives_a_calibration_or_a_calibration_error(args):
    A, B, kwargs = args
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", calibration.CalibrationWarning)
        try:
            cal = calibration.calibrate(A, B, **kwargs)
        except calibration.CalibrationError:
            return
    se3.check_transforms(cal.X)
    se3.check_transforms(cal.T_world_base)
    assert np.all(np.isfinite(list(cal.residuals.summary().values())))


JUNK_ARRAYS = st.one_of(
    st.tuples(st.sampled_from([(5, 4, 4), (5, 3), (4, 4), (0, 4, 4), (2, 4, 4), (5, 4, 4, 4)]),
              st.sampled_from(JUNK_VALUES) | ANY_FLOAT).map(lambda sv: np.full(*sv)),
    npst.arrays(float, npst.array_shapes(min_dims=1, max_dims=4, max_side=5), elements=ANY_FLOAT),
    st.lists(MDP_WEIRD, max_size=4), MDP_WEIRD)


@SLOW
@given(fn=st.sampled_from(["tsai_lenz", "park_martin", "world_to_base", "to_base", "to_base_T"]), junk=JUNK_ARRAYS)
def test_calibration_entry_points_refuse_junk_with_calibration_errors(fn, junk):
    s = SESSION
    args = {"tsai_lenz": (s.T_base_tool, junk), "park_martin": (junk, s.T_world_tracker),
            "world_to_base": (s.T_base_tool, s.T_world_tracker, junk), "to_base": (junk, np.eye(4)),
            "to_base_T": (np.zeros((2, 3)), junk)}[fn]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", calibration.CalibrationWarning)
        try:
            getattr(calibration, fn.removesuffix("_T"))(*args)
        except (calibration.CalibrationError, se3.SE3Error):
            pass


def _session_csvs():
    out = []
    for T in (SESSION.T_base_tool, SESSION.T_world_tracker):
        buf = io.StringIO()
        w = csv.writer(buf)
        w.writerow(vive.CSV_COLUMNS)
        for t, p, q in zip(np.arange(len(T), dtype=float), *se3.pose_to_xyz_quat(T)):
            w.writerow([repr(float(v)) for v in (t, *p, *q)])
        out.append(buf.getvalue().encode())
    return out


SESSION_CSVS = _session_csvs()
FLAG_VALUES = st.one_of(ANY_FLOAT.map(repr), st.sampled_from(["0", "-1", "1e999", "nan", "inf", "1e-300"]))


@st.composite
def cli_arguments(draw):
    which = draw(st.sampled_from([0, 1, None]))
    files = [_mutate_bytes(draw, f) if which == i else f for i, f in enumerate(SESSION_CSVS)]
    flags = []
    for flag in ("--rotation-noise-deg", "--max-residual-deg", "--max-residual-mm"):
        if draw(st.integers(0, 3)) == 0:
            flags.append(f"{flag}={draw(FLAG_VALUES)}")
    return files, flags


@SLOW
@given(args=cli_arguments())
def test_fuzz_calibrate_cli_exits_0_or_2(tmp_path, args):
    """The ``calibrate`` command: a result (exit 0) or one line on stderr (exit 2), never a traceback."""
    (poses, tracker), flags = args
    (tmp_path / "poses.csv").write_bytes(poses)
    (tmp_path / "tracker.csv").write_bytes(tracker)
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), warnings.catch_warnings():
        warnings.simplefilter("ignore", calibration.CalibrationWarning)
        code = calibrate_cli.main([str(tmp_path / "poses.csv"), str(tmp_path / "tracker.csv"), *flags])
    assert code in (0, 2)
    if code == 2:
        assert err.getvalue().startswith("calibrate: error: ") and err.getvalue().count("\n") == 1
    else:
        assert "X = T_tool_tracker" in out.getvalue()


def test_calibration_regressions_are_calibration_errors():
    A, B = SESSION.T_base_tool.copy(), SESSION.T_world_tracker.copy()
    with pytest.raises(calibration.CalibrationError):          # OverflowError before 3672435
        calibration.calibrate(A, B, rotation_noise_deg=10**400)
    far = A.copy()
    far[0, 0, 3] = 1e308                                        # returned a NaN X before 3672435
    with pytest.raises(calibration.CalibrationError):
        calibration.calibrate(far, B)
    X = calibration.tsai_lenz(A, B)
    with pytest.raises(calibration.CalibrationError):          # a stack as X: a broadcast error before 3672435
        calibration.world_to_base(A, B, np.stack([X, X]))


@pytest.mark.parametrize("junk", [{}, "abc", [[1, 2], [3]], "list-10**400", "complex"],
                         ids=["dict", "text", "ragged", "10**400", "complex"])
def test_calibration_entry_points_refuse_non_numbers_with_calibration_errors(junk):
    """Found by Hypothesis: a dict, text or a ragged list was a TypeError / ValueError from numpy, a Python list
    holding 10**400 an OverflowError, and complex poses were accepted with their imaginary part dropped."""
    A, B = SESSION.T_base_tool, SESSION.T_world_tracker
    if junk == "list-10**400":
        junk = A.tolist()
        junk[0][0][3] = 10**400
    elif junk == "complex":
        junk = A + 1e-3j
    calibration.tsai_lenz(A, B)         # the clean input solves
    for call in (lambda: calibration.calibrate(junk, B), lambda: calibration.tsai_lenz(A, junk),
                 lambda: calibration.park_martin(junk, B), lambda: calibration.world_to_base(A, B, junk),
                 lambda: calibration.to_base(junk, np.eye(4)), lambda: calibration.to_base(np.zeros(3), junk)):
        with pytest.raises(calibration.CalibrationError):
            call()


def test_calibrate_cli_header_error_is_one_line(tmp_path, capsys):
    """Found by review of the CLI property: a quoted header cell holding a newline (or an escape sequence) was
    printed as-is, so the "one line on stderr" of exit status 2 became two (or drove the terminal)."""
    path = tmp_path / "bad.csv"
    path.write_text('"timestamp\nx\x1b[31m",y\n', encoding="utf-8")
    assert calibrate_cli.main([str(path), str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "\x1b" not in err and "header should be" in err


@pytest.mark.parametrize("method", [["tsai_lenz"], {}, None, 3])
def test_calibrate_refuses_a_method_that_is_not_a_name(method):
    """Found by Hypothesis: an unhashable method (a list, a dict) was a TypeError from the dict lookup."""
    with pytest.raises(calibration.CalibrationError):
        calibration.calibrate(SESSION.T_base_tool, SESSION.T_world_tracker, method=method)

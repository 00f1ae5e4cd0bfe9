"""The RLC tool reproduces thesis chapter 4 (Tables 4.3-4.9) and rejects bad input clearly."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest
from notebook_runner import ROOT

from irl_course.robot import rlc
from irl_course.robot.rlc import RLCError, UseCase

# Every RLC score printed in Tables 4.3-4.7 (three decimals), by Table 4.9's abbreviations.
PRINTED = {
    "I-PP 1": 2.846, "I-PP 2": 2.852, "I-PP 3": 3.765,        # Table 4.3
    "I-MP 1": 1.609, "I-MP 2": 1.625, "I-MP 3": 1.640,        # Table 4.4
    "LSR 1": 1.750, "LSR 2": 2.500, "LSR 3": 3.821,           # Table 4.5
    "RN 1": 3.529, "RN 2": 3.784, "RN 3": 3.789,              # Table 4.6
    "DMRI 1": 2.642, "DMRI 2": 2.742, "DMRI 3": 3.147,        # Table 4.7
}
TRUNCATED = "DMRI 1"  # 6.65 / 2.8 = 2.642857...: the thesis printed 2.642, rounding gives 2.643
TABLE_4_9 = ["I-MP 1", "I-MP 2", "I-MP 3", "LSR 1", "LSR 2", "DMRI 1", "DMRI 2", "I-PP 1", "I-PP 2", "DMRI 3",
             "RN 1", "I-PP 3", "RN 2", "RN 3", "LSR 3"]
TABLE_4_8 = np.array([[4, 3, 4, 4, 0],     # observations, amount of scores 1..5
                      [11, 0, 4, 0, 0],    # actions
                      [3, 1, 3, 7, 1],     # reward
                      [0, 3, 3, 8, 1]])    # simulation


@pytest.fixture(scope="module")
def thesis():
    return rlc.thesis_use_cases()


def good(**changes) -> dict:
    case = {"name": "mine", "scores": {"observations": 2, "actions": 1, "reward": 3, "simulation": 4},
            "weights": {"observations": 0.5, "actions": 0.5, "reward": 1.0, "simulation": 1.0}}
    case.update(changes)
    return case


# -- the thesis' numbers -------------------------------------------------------------------------------
def test_fifteen_use_cases_load_with_one_call(thesis):
    assert [c.name for c in thesis] == list(PRINTED)
    assert all(c.description and c.company and c.actions and c.states and c.reward_ideas for c in thesis)


@pytest.mark.parametrize("name", [n for n in PRINTED if n != TRUNCATED])
def test_printed_scores_of_tables_4_3_to_4_7(thesis, name):
    case = next(c for c in thesis if c.name == name)
    assert round(case.score, 3) == PRINTED[name]
    assert case.printed_score == PRINTED[name]


def test_one_printed_score_is_truncated_not_rounded(thesis):
    case = next(c for c in thesis if c.name == TRUNCATED)
    assert case.score == pytest.approx((1 * 0.5 + 1 * 0.5 + 3 * 0.8 + 4 * 1.0) / 2.8)
    assert round(case.score, 3) == 2.643 and math.floor(case.score * 1000) / 1000 == PRINTED[TRUNCATED]
    assert [c.name for c in thesis if round(c.score, 3) != c.printed_score] == [TRUNCATED]  # the only one


def test_table_4_9_order_includes_the_not_achievable_case(thesis):
    assert [c.name for c in rlc.rank(thesis, include_not_achievable=True)] == TABLE_4_9


def test_ranking_leaves_out_not_achievable_by_default(thesis):
    ranked = rlc.rank(thesis)
    assert [c.name for c in ranked] == TABLE_4_9[:-1]
    lsr3 = next(c for c in thesis if c.name == "LSR 3")
    assert not lsr3.achievable and lsr3.blockers == ["reward", "simulation"]
    assert [c.name for c in thesis if not c.achievable] == ["LSR 3"]


def test_table_4_8_counts(thesis):
    counts = rlc.score_distribution(thesis)
    assert counts.dtype.kind == "i"
    np.testing.assert_array_equal(counts, TABLE_4_8)


def test_colours_are_the_rounded_score(thesis):
    by_name = {c.name: c for c in thesis}
    assert by_name["I-MP 1"].colour == "yellow"    # 1.609 -> 2
    assert by_name["DMRI 3"].colour == "orange"    # 3.147 -> 3
    assert by_name["RN 1"].colour == "red"         # 3.529 -> 4
    assert by_name["LSR 2"].colour == "orange"     # 2.5 exactly: halves round up
    assert [rlc.colour(s) for s in (1, 1.49, 1.5, 2, 3, 4, 4.5, 5)] == \
        ["green", "green", "yellow", "yellow", "orange", "red", "blue", "blue"]


# -- the score itself ------------------------------------------------------------------------------------
def test_eq_4_2_by_hand():
    assert rlc.rlc_score([3, 1, 3, 3], [0.8, 0.2, 0.8, 0.8]) == pytest.approx(7.4 / 2.6)
    assert rlc.rlc_score([5, 1], [0, 1]) == 1.0          # any number of variables; weight 0 ignores a score
    assert rlc.rlc_score([2, 2, 2, 2], [3, 1, 7, 2]) == pytest.approx(2.0)


def test_scaling_all_weights_does_not_change_s(thesis):
    case = thesis[0]
    scaled = UseCase(**{**case.to_dict(), "weights": {k: 10 * v for k, v in case.weights.items()}})
    assert scaled.score == pytest.approx(case.score)


def test_a_five_blocks_even_with_zero_weight():
    case = use(scores={"observations": 1, "actions": 1, "reward": 1, "simulation": 5},
               weights={"observations": 1, "actions": 1, "reward": 1, "simulation": 0})
    assert case.score == 1.0 and not case.achievable and "not achievable" in case.verdict


def use(**changes) -> UseCase:
    return rlc.use_case_from_dict(good(**changes))


def test_sensitivity_matches_the_derivative_and_the_sweep(thesis):
    case = next(c for c in thesis if c.name == "DMRI 1")
    slopes = rlc.weight_sensitivity(case)
    for var in rlc.VARIABLES:
        h = 1e-6
        numeric = (case.with_weight(var, case.weights[var] + h).score - case.score) / h
        assert slopes[var] == pytest.approx(numeric, abs=1e-5)
    values, s = rlc.weight_sweep(case, "simulation", [0.0, 1.0, 3.0])
    assert s[1] == pytest.approx(case.score)
    assert s[0] == pytest.approx((0.5 + 0.5 + 2.4) / 1.8)
    assert np.all(np.diff(s) > 0)                 # more weight on the 4 pulls S toward 4
    assert slopes["actions"] < 0                  # more weight on a 1 hides the hard parts


def test_weight_sweep_to_all_zero_gives_nan():
    case = use(weights={"observations": 0, "actions": 0, "reward": 0, "simulation": 1})
    _, s = rlc.weight_sweep(case, "simulation", [0.0, 1.0])
    assert np.isnan(s[0]) and s[1] == 4.0


# -- bad input ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("changes, message", [
    ({"scores": {"observations": 6, "actions": 1, "reward": 3, "simulation": 4}}, r"'mine'.*scores\['observations'\].*out of range"),
    ({"scores": {"observations": 0, "actions": 1, "reward": 3, "simulation": 4}}, r"scores\['observations'\].*out of range"),
    ({"scores": {"observations": 2, "actions": 1.5, "reward": 3, "simulation": 4}}, r"scores\['actions'\] must be an integer"),
    ({"scores": {"observations": 2, "actions": "1", "reward": 3, "simulation": 4}}, r"scores\['actions'\] must be an integer"),
    ({"scores": {"observations": 2, "actions": True, "reward": 3, "simulation": 4}}, r"scores\['actions'\] must be an integer"),
    ({"scores": {"observations": 2, "actions": float("nan"), "reward": 3, "simulation": 4}}, r"scores\['actions'\] is NaN"),
    ({"weights": {"observations": -0.1, "actions": 1, "reward": 1, "simulation": 1}}, r"weights\['observations'\].*negative"),
    ({"weights": {"observations": float("nan"), "actions": 1, "reward": 1, "simulation": 1}}, r"weights\['observations'\].*finite"),
    ({"weights": {"observations": 0, "actions": 0, "reward": 0, "simulation": 0}}, r"'mine': weights sum to zero"),
    ({"weights": {"observations": 1, "actions": 1, "reward": 1}}, r"weights is missing 'simulation'"),
    ({"scores": {"observations": 2, "actions": 1, "reward": 3, "simulation": 4, "safety": 2}}, r"scores has unknown variable.*'safety'"),
    ({"scores": [2, 1, 3, 4]}, r"scores must map each of"),
    ({"name": ""}, r"non-empty name"),
])
def test_bad_use_cases_are_rejected_with_name_and_field(changes, message):
    with pytest.raises(RLCError, match=message):
        use(**changes)


def test_integral_float_scores_are_accepted_not_rounded():
    assert use(scores={"observations": 2.0, "actions": 1, "reward": 3, "simulation": 4}).scores["observations"] == 2


def test_rlc_score_validates_too():
    with pytest.raises(RLCError, match="out of range"):
        rlc.rlc_score([6, 1], [1, 1])
    with pytest.raises(RLCError, match="sum to zero"):
        rlc.rlc_score([1, 1], [0, 0])
    with pytest.raises(RLCError, match="one length"):
        rlc.rlc_score([1, 1, 1], [1, 1])


def write(tmp_path, text: str):
    path = tmp_path / "cases.json"
    path.write_text(text)
    return path


def test_json_syntax_error_reports_file_line_and_column(tmp_path):
    path = write(tmp_path, '{"use_cases": [\n  {"name": "a",\n   "scores": {,}\n]}')
    with pytest.raises(RLCError, match=rf"{path}: invalid JSON at line 3, column 15"):
        rlc.load_use_cases(path)


def test_nan_in_a_file_is_rejected(tmp_path):
    text = json.dumps([good()]).replace("0.5", "NaN", 1)
    with pytest.raises(RLCError, match="NaN is not allowed"):
        rlc.load_use_cases(write(tmp_path, text))


def test_a_repeated_key_is_an_error_not_silently_dropped(tmp_path):
    text = json.dumps([good()]).replace('"reward": 3', '"reward": 3, "reward": 1')
    with pytest.raises(RLCError, match="'reward' appear twice"):
        rlc.load_use_cases(write(tmp_path, text))


def test_bad_use_case_in_a_file_reports_index_and_name(tmp_path):
    bad = good(name="second")
    bad["scores"] = {**bad["scores"], "reward": 7}
    path = write(tmp_path, json.dumps({"use_cases": [good(), bad]}))
    with pytest.raises(RLCError, match=rf"{path}: use case #1 \('second'\): scores\['reward'\]"):
        rlc.load_use_cases(path)


@pytest.mark.parametrize("payload, message", [
    ([{**good(), "colour": "red"}], r"use case #0 \('mine'\): unknown field\(s\) 'colour'"),
    ([{"name": "x", "scores": good()["scores"]}], r"use case #0 \('x'\): missing field\(s\) 'weights'"),
    ([good(), good()], r"names must be unique"),
    ([], r"non-empty list"),
    ({"use_cases": [good()], "extra": 1}, r"unknown top-level field"),
    ([3], r"use case #0: expected a JSON object"),
])
def test_malformed_files_say_where(tmp_path, payload, message):
    with pytest.raises(RLCError, match=message):
        rlc.load_use_cases(write(tmp_path, json.dumps(payload)))


def test_missing_file_is_a_clear_error(tmp_path):
    with pytest.raises(RLCError, match="cannot read the file"):
        rlc.load_use_cases(tmp_path / "nope.json")


def test_one_object_or_a_list_both_load(tmp_path):
    assert len(rlc.load_use_cases(write(tmp_path, json.dumps(good())))) == 1
    assert len(rlc.load_use_cases(write(tmp_path, json.dumps([good(), good(name="b")])))) == 2


def test_template_loads_and_round_trips(thesis):
    (case,) = rlc.parse_use_cases(rlc.template_text(), source="template")
    assert 1 <= case.score <= 5
    again = rlc.use_case_from_dict(thesis[3].to_dict())
    assert again == thesis[3] and again.score == thesis[3].score


# -- the command line -------------------------------------------------------------------------------------
def cli(*args, env=None):
    return subprocess.run([sys.executable, "-m", "irl_course", "rlc", *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=120, env={**os.environ, **(env or {})})


def test_cli_score_rank_and_plot(tmp_path):
    done = cli("score", "thesis")
    assert done.returncode == 0, done.stderr
    assert "\033[" not in done.stdout                      # not a TTY: no colour codes
    assert "2.643" in done.stdout and "LSR 3" in done.stdout and "NOT ACHIEVABLE" in done.stdout
    assert "14 of 15 use case(s) achievable" in done.stdout
    ranked = cli("rank", "thesis")
    assert ranked.returncode == 0, ranked.stderr
    rows = [line.split()[1] + " " + line.split()[2] for line in ranked.stdout.splitlines()
            if line[:3].strip().isdigit()]
    assert rows == TABLE_4_9[:-1] and "left out" in ranked.stdout
    assert "LSR 3" in cli("rank", "thesis", "--all").stdout.splitlines()[-1]
    out = tmp_path / "fig.png"
    done = cli("plot", "thesis", "-o", str(out))
    assert done.returncode == 0, done.stderr
    assert out.stat().st_size > 10_000


def test_cli_scores_a_user_file_and_reports_errors(tmp_path):
    template = cli("template")
    path = tmp_path / "mine.json"
    path.write_text(template.stdout)
    done = cli("score", str(path))
    assert done.returncode == 0 and "My use case 1" in done.stdout
    path.write_text(template.stdout.replace('"reward": 3', '"reward": 9'))
    done = cli("score", str(path))
    assert done.returncode == 2 and "use case #0 ('My use case 1')" in done.stderr and "reward" in done.stderr


def test_cli_help_teaches_the_method():
    done = cli("--help")
    assert done.returncode == 0
    assert "w.x / sum(w)" in done.stdout and "not achievable" in done.stdout and "green" in done.stdout

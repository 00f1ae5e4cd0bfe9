"""The capstone table's regenerator: adding new trials to the shipped table without the old records files."""

import json
import shutil

from benchmarks import make_capstone_results as mcr
from irl_course.capstone import grid


def trial(method="rl_ddpg", viapoints=4, seed=0, success=0.0, **extra):
    return dict(method=method, viapoints=viapoints, seed=seed, stage="tcp", success_rate=success, **extra)


def test_merge_replaces_the_same_cell_and_seed_only():
    shipped = [trial(seed=0), trial(seed=1), trial(network="large", seed=0), trial(method="bc", seed=0)]
    new = [trial(seed=1, success=1.0), trial(seed=2, success=0.5)]
    merged = mcr.merge_shipped(shipped, new)
    assert len(merged) == 5
    assert [t["success_rate"] for t in merged if t["method"] == "rl_ddpg" and "network" not in t] == [0.0, 1.0, 0.5]
    assert sum(t.get("network") == "large" for t in merged) == 1        # another network is another cell


def test_round_floats_keeps_six_significant_digits_and_is_idempotent():
    value = {"frechet": 0.09440412183323973, "weights": [[-0.5773502691896258, 1e-17]], "seed": 3, "m": "x"}
    once = mcr.round_floats(value)
    assert once == {"frechet": 0.0944041, "weights": [[-0.57735, 1e-17]], "seed": 3, "m": "x"}
    assert mcr.round_floats(once) == once


def test_shipped_with_no_new_trials_rewrites_the_same_table(tmp_path):
    out = tmp_path / "capstone_results.json"
    shutil.copy(grid.RESULTS_PATH, out)
    empty = tmp_path / "none.jsonl"
    empty.write_text("")
    assert mcr.main(["--trials", str(empty), "--no-run", "--shipped", "--out", str(out)]) == 0
    before, after = json.loads(grid.RESULTS_PATH.read_text()), json.loads(out.read_text())
    assert after["trials"] == before["trials"]
    assert after["summary"] == before["summary"]
    assert out.with_suffix(".md").read_text() == grid.RESULTS_PATH.with_suffix(".md").read_text()
    # one trial per line: the file has about as many lines as trials plus the pretty-printed summary
    lines = out.read_text().splitlines()
    assert sum(line.startswith('  {"method"') for line in lines) == len(before["trials"])

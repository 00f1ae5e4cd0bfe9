"""The sweep runner (irl_course/sweep.py): grid expansion, resume, failures and retries, backends, aggregation."""

import json
import os
import sys
import types

import numpy as np
import pytest
from scipy.stats import trim_mean

from irl_course import sweep as sw
from irl_course.utils.stats import iqm

# Comparable fields of a record (timings, hosts and the backend's name differ between runs).
SAME = ("trial_id", "target", "settings", "seed", "status", "result", "attempts")


def _lines(path):
    return path.read_text().splitlines() if path.exists() else []


def _grid(tmp_path, **extra):
    return {"target": "sweep_targets:quadratic",
            "settings": {"x": [1, 2, 3], "scale": 1.0, "log": str(tmp_path / "calls.log")}, "seeds": 2, **extra}


# ----------------------------------------------------------------------------------------- grid and spec

def test_grid_expands_to_the_cartesian_product_times_seeds_in_order():
    spec = {"target": "sweep_targets:quadratic", "settings": {"x": [1, 2], "scale": [1.0, 2.0, 3.0]}, "seeds": [7, 9]}
    trials = sw.expand(spec)
    assert len(trials) == 2 * 3 * 2
    assert [(t["settings"]["x"], t["settings"]["scale"], t["seed"]) for t in trials[:4]] == [
        (1, 1.0, 7), (1, 1.0, 9), (1, 2.0, 7), (1, 2.0, 9)]
    ids = [t["trial_id"] for t in trials]
    assert len(set(ids)) == len(ids) and all(len(i) == 16 for i in ids)
    # stable: the same trial hashes the same whatever the key order, and differs with the seed
    assert sw.trial_id("m:f", {"a": 1, "b": 2}, 0) == sw.trial_id("m:f", {"b": 2, "a": 1}, 0)
    assert sw.trial_id("m:f", {"a": 1}, 0) != sw.trial_id("m:f", {"a": 1}, 1)
    assert trials[0]["trial_id"] == sw.trial_id("sweep_targets:quadratic", {"x": 1, "scale": 1.0}, 7)


def test_scalar_settings_int_seeds_and_several_grids():
    spec = {"seeds": 3, "target": "sweep_targets:quadratic",
            "grids": [{"settings": {"x": [1, 2]}}, {"settings": {"x": 1}}, {"settings": {"x": 5}, "seeds": [11]}]}
    trials = sw.expand(spec)
    # grid 2 repeats grid 1's x=1 trials: kept once
    assert [(t["settings"]["x"], t["seed"]) for t in trials] == [
        (1, 0), (1, 1), (1, 2), (2, 0), (2, 1), (2, 2), (5, 11)]


@pytest.mark.parametrize("spec, message", [
    ({"target": "sweep_targets:quadratic", "setings": {}}, "unknown spec key"),
    ({"target": "no_colon"}, "module:function"),
    ({"target": "sweep_targets:quadratic", "settings": {"seed": [1]}}, "'seed' is not a setting"),
    ({"target": "sweep_targets:quadratic", "seeds": 0}, "at least one seed"),
    ({"target": "sweep_targets:quadratic", "settings": {"x": []}}, "no values"),
])
def test_bad_specs_are_refused_with_a_reason(spec, message):
    with pytest.raises(sw.SpecError, match=message):
        sw.expand(spec)


def test_a_target_that_does_not_import_stops_before_anything_runs(tmp_path):
    out = tmp_path / "r.jsonl"
    with pytest.raises(sw.SpecError, match="cannot import target"):
        sw.sweep({"target": "sweep_targets:no_such_function"}, out=out, backend="serial", progress=False)
    assert not out.exists()


def test_json_and_toml_spec_files_give_the_same_trials(tmp_path):
    (tmp_path / "s.json").write_text(json.dumps({"target": "sweep_targets:quadratic",
                                                 "settings": {"x": [1, 2], "scale": 2.0}, "seeds": [0, 1]}))
    (tmp_path / "s.toml").write_text('target = "sweep_targets:quadratic"\nseeds = [0, 1]\n\n'
                                     '[settings]\nx = [1, 2]\nscale = 2.0\n')
    assert sw.expand(tmp_path / "s.json") == sw.expand(str(tmp_path / "s.toml"))


# ------------------------------------------------------------------------------------- records and resume

def test_records_hold_results_timings_and_versions(tmp_path):
    out = tmp_path / "r.jsonl"
    records = sw.sweep(_grid(tmp_path), out=out, backend="serial", progress=False)
    assert len(records) == 6 == len(_lines(out))
    rec = records[0]
    assert rec["status"] == "ok" and rec["error"] is None and rec["attempts"] == 1
    assert rec["result"] == {"value": 1.0, "success": False, "curve": [0, 1, 2]}  # numpy converted
    assert rec["wall_s"] >= 0 and rec["cpu_s"] >= 0
    assert set(rec["versions"]) >= {"python", "numpy", "torch", "irl_course"}
    assert rec["backend"] == "serial"
    assert json.loads(_lines(out)[0]) == rec


def test_resume_skips_trials_already_recorded_ok(tmp_path):
    out, log = tmp_path / "r.jsonl", tmp_path / "calls.log"
    first = sw.sweep(_grid(tmp_path), out=out, backend="serial", progress=False)
    assert len(_lines(log)) == 6
    again = sw.sweep(_grid(tmp_path), out=out, backend="serial", progress=False)
    assert len(_lines(log)) == 6 and len(_lines(out)) == 6  # nothing ran, nothing appended
    assert again == first
    # widen the grid: only the new trials run
    wider = _grid(tmp_path)
    wider["settings"]["x"] = [1, 2, 3, 4]
    records = sw.sweep(wider, out=out, backend="serial", progress=False)
    assert len(_lines(log)) == 8 and len(records) == 8 and len(_lines(out)) == 8


def test_a_torn_last_line_is_ignored_and_does_not_swallow_the_next_record(tmp_path):
    out = tmp_path / "r.jsonl"
    sw.sweep(_grid(tmp_path, seeds=1), out=out, backend="serial", progress=False)
    text = out.read_text().splitlines()
    out.write_text("\n".join(text[:-1]) + "\n" + text[-1][: len(text[-1]) // 2])  # as a kill mid-write leaves it
    assert len(sw.load_records(out)) == 2
    records = sw.sweep(_grid(tmp_path, seeds=1), out=out, backend="serial", progress=False)
    assert [r["status"] for r in records] == ["ok"] * 3
    assert len(sw.load_records(out)) == 3


def test_a_failing_trial_is_retried_once_recorded_and_the_sweep_goes_on(tmp_path, capsys):
    out, log = tmp_path / "r.jsonl", tmp_path / "fails.log"
    spec = {"seeds": [0, 1], "grids": [
        {"target": "sweep_targets:always_fails", "settings": {"log": str(log)}},
        {"target": "sweep_targets:quadratic", "settings": {"x": [2]}},
        {"target": "sweep_targets:fails_once", "settings": {"marker_dir": str(tmp_path)}},
        {"target": "sweep_targets:not_a_dict", "seeds": [0]}]}
    records = sw.sweep(spec, out=out, backend="serial", progress=True)
    assert [r["status"] for r in records] == ["failed", "failed", "ok", "ok", "ok", "ok", "failed"]
    failed = records[0]
    assert failed["attempts"] == 2 and failed["result"] is None
    assert "ValueError: boom at seed 0" in failed["error"] and "Traceback" in failed["error"]
    assert len(_lines(log)) == 4  # two seeds, two attempts each
    retried = records[4]
    assert retried["attempts"] == 2 and "transient failure" in retried["first_error"] and retried["error"] is None
    assert "returned a list" in records[6]["error"]
    assert "boom at seed 1" in capsys.readouterr().err  # the failure is reported as it happens
    # a rerun retries the failed trials (once more each) and skips the rest
    records = sw.sweep(spec, out=out, backend="serial", progress=False)
    assert len(_lines(log)) == 8
    assert [r["status"] for r in records] == ["failed", "failed", "ok", "ok", "ok", "ok", "failed"]


# ----------------------------------------------------------------------------------------------- backends

def test_the_process_backend_gives_the_records_the_serial_backend_gives(tmp_path):
    spec = {"seeds": [0, 1], "grids": [
        {"target": "sweep_targets:quadratic", "settings": {"x": [1, 2, 3]}},
        {"target": "sweep_targets:always_fails"}]}
    serial = sw.sweep(spec, out=tmp_path / "serial.jsonl", backend="serial", progress=False)
    parallel = sw.sweep(spec, out=tmp_path / "process.jsonl", backend="process", workers=2, progress=False)
    assert [r["backend"] for r in parallel] == ["process"] * len(parallel)
    assert [{k: r[k] for k in SAME} for r in parallel] == [{k: r[k] for k in SAME} for r in serial]
    hosts = {r["host"].rsplit(":", 1)[1] for r in parallel if r["host"]}
    assert str(os.getpid()) not in hosts  # they ran in other processes


def test_a_worker_process_that_dies_is_a_failed_trial_not_a_stopped_sweep(tmp_path):
    spec = {"seeds": [0], "grids": [{"target": "sweep_targets:crashes_process"},
                                    {"target": "sweep_targets:quadratic", "settings": {"x": [1, 2]}}]}
    records = sw.sweep(spec, out=tmp_path / "r.jsonl", backend="process", workers=1, progress=False)
    assert [r["status"] for r in records] == ["failed", "ok", "ok"]
    assert records[0]["attempts"] == 2 and "worker process died" in records[0]["error"]


def test_auto_backend_choice(monkeypatch):
    monkeypatch.setattr(sw, "_ray_importable", lambda: False)
    assert sw._choose_backend("auto", None, 1) == "serial"
    assert sw._choose_backend("auto", None, 2) == "process"
    with pytest.raises(ImportError, match=r"pip install -e \.\[scale\]"):
        sw._choose_backend("auto", "ray://head:10001", 1)
    monkeypatch.setattr(sw, "_ray_importable", lambda: True)
    assert sw._choose_backend("auto", None, 2) == "ray"
    assert sw._choose_backend("auto", "auto", 1) == "ray"
    assert sw._choose_backend("auto", None, 1) == "serial"
    with pytest.raises(ValueError, match="backend must be one of"):
        sw._choose_backend("dask", None, 1)


def test_the_ray_backend_gives_the_records_the_serial_backend_gives(tmp_path):
    pytest.importorskip("ray", reason="Ray is not installed (it is the optional extra: pip install -e .[scale])")
    spec = {"seeds": [0, 1], "grids": [{"target": "sweep_targets:quadratic", "settings": {"x": [1, 2]}},
                                       {"target": "sweep_targets:always_fails"}]}
    serial = sw.sweep(spec, out=tmp_path / "serial.jsonl", backend="serial", progress=False)
    on_ray = sw.sweep(spec, out=tmp_path / "ray.jsonl", backend="ray", workers=2, progress=False)
    assert [{k: r[k] for k in SAME} for r in on_ray] == [{k: r[k] for k in SAME} for r in serial]
    assert all(r["versions"].get("ray") for r in on_ray)


class _FakeRef:
    """An object ref: hashable, resolved (run) on get."""

    def __init__(self, function, task):
        self.run = lambda: function(task)


class _FakeRay(types.ModuleType):
    """Just enough of Ray's core API (init, remote, wait, get) to run the Ray backend's logic in-process."""

    __version__ = "0.0-fake"

    def __init__(self):
        super().__init__("ray")
        self.inits, self.options, self.up = [], [], False

    def is_initialized(self):
        return self.up

    def init(self, **kwargs):
        self.inits.append(kwargs)
        self.up = True

    def shutdown(self):
        self.up = False

    def remote(self, **options):
        self.options.append(options)
        return lambda function: types.SimpleNamespace(remote=lambda task: _FakeRef(function, task))

    def wait(self, refs, num_returns=1):
        return refs[:num_returns], refs[num_returns:]

    def get(self, ref):
        return ref.run()

    def cancel(self, ref, force=False):
        pass


def test_the_ray_backend_logic_on_a_stand_in_for_ray(tmp_path, monkeypatch):
    fake = _FakeRay()
    monkeypatch.setitem(sys.modules, "ray", fake)
    spec = {"seeds": [0, 1], "grids": [{"target": "sweep_targets:quadratic", "settings": {"x": [1, 2]}},
                                       {"target": "sweep_targets:fails_once", "settings": {"marker_dir": str(tmp_path)}},
                                       {"target": "sweep_targets:always_fails"}]}
    serial = sw.sweep(spec, out=tmp_path / "serial.jsonl", backend="serial", progress=False)
    for marker in tmp_path.glob("seed*"):
        marker.unlink()
    on_ray = sw.sweep(spec, out=tmp_path / "ray.jsonl", address="ray://head:10001", progress=False)
    assert fake.inits == [{"address": "ray://head:10001", "log_to_driver": False}] and not fake.up
    assert fake.options == [{"num_cpus": 1, "max_retries": 0}]  # a crashed task is our failed attempt, not Ray's retry
    assert [r["backend"] for r in on_ray] == ["ray"] * len(on_ray)
    assert [{k: r[k] for k in SAME} for r in on_ray] == [{k: r[k] for k in SAME} for r in serial]
    assert {r["versions"]["ray"] for r in on_ray} == {"0.0-fake"}
    sw.sweep({**spec, "seeds": [2]}, out=tmp_path / "ray.jsonl", backend="ray", workers=2, progress=False)
    assert fake.inits[-1] == {"num_cpus": 2, "include_dashboard": False, "log_to_driver": False}


# ---------------------------------------------------------------------------------------------- aggregate

def _made_up(values_by_method, failed=()):
    records = []
    for method, values in values_by_method.items():
        for seed, value in enumerate(values):
            records.append({"trial_id": f"{method}-{seed}", "settings": {"method": method, "lr": 0.1}, "seed": seed,
                            "status": "ok", "result": {"success": value, "eval": {"mean": 10 * value}}})
    for method in failed:
        records.append({"trial_id": f"{method}-f", "settings": {"method": method, "lr": 0.1}, "seed": 99,
                        "status": "failed", "result": None})
    return records


def test_iqm_is_rliables_trimmed_mean_of_the_middle_half():
    assert iqm(np.arange(1.0, 9.0)) == pytest.approx(4.5)  # mean of 3, 4, 5, 6
    assert iqm(np.array([0.0, 1.0, 2.0, 100.0])) == pytest.approx(1.5)  # the outlier is cut
    x = np.random.default_rng(0).normal(size=17)
    assert iqm(x) == pytest.approx(trim_mean(x, 0.25))


def test_aggregate_groups_means_intervals_and_failures():
    values = {"a": [1.0, 2.0, 3.0, 4.0, 100.0], "b": [0.0, 0.0, 1.0, 1.0]}
    rows = sw.aggregate(_made_up(values, failed=["b"]), by=["method"], metric="success")
    assert [(r["method"], r["n"], r["failed"]) for r in rows] == [("a", 5, 0), ("b", 4, 1)]
    a = rows[0]
    assert a["mean"] == pytest.approx(22.0) and a["median"] == 3.0
    assert a["iqm"] == pytest.approx(3.0)  # trim one from each end of 5: mean of 2, 3, 4
    assert a["ci_low"] <= a["mean"] <= a["ci_high"] and a["ci_low"] >= 1.0 and a["ci_high"] <= 100.0
    assert a["iqm_low"] <= a["iqm"] <= a["iqm_high"]
    # seeded: the same numbers every time; another seed draws other resamples, the mean stays
    assert sw.aggregate(_made_up(values), by="method", metric="success")[0] == {**a, "failed": 0}
    other = sw.aggregate(_made_up(values), by="method", metric="success", seed=1)[0]
    assert other["mean"] == a["mean"] and other["ci_low"] <= other["mean"] <= other["ci_high"]
    # nested metrics, booleans as 0/1, no grouping, a duplicate record counted once
    records = _made_up(values) + _made_up({"a": [1.0]})
    assert sw.aggregate(records, by=[], metric="eval.mean")[0]["n"] == 9
    flags = [{"trial_id": str(i), "settings": {}, "seed": i, "status": "ok", "result": {"ok": i % 4 != 0}}
             for i in range(8)]
    assert sw.aggregate(flags, metric="ok")[0]["mean"] == pytest.approx(0.75)


def test_a_constant_metric_has_a_zero_width_interval_and_one_value_is_its_own_interval():
    row = sw.aggregate(_made_up({"a": [0.5] * 6}), by="method", metric="success")[0]
    assert row["ci_low"] == row["mean"] == row["ci_high"] == row["iqm"] == 0.5
    row = sw.aggregate(_made_up({"a": [2.0]}), by="method", metric="success")[0]
    assert (row["n"], row["ci_low"], row["ci_high"], row["std"]) == (1, 2.0, 2.0, 0.0)


def test_format_table_is_markdown_with_one_row_per_group():
    rows = sw.aggregate(_made_up({"a": [1.0, 2.0], "b": [3.0]}, failed=["c"]), by="method", metric="success")
    table = sw.format_table(rows).splitlines()
    assert table[0] == "| method | n | success mean [95% CI] | IQM [95% CI] | failed |"
    assert table[1] == "|---|---|---|---|---|"
    assert table[2].startswith("| a | 2 | 1.5 [1, 2] | 1.5 [")
    assert table[4] == "| c | 0 | – | – | 1 |"
    assert sw.format_table([]) == "(no records)"


# ------------------------------------------------------------------------------------------- command line

def test_command_line_sweep_then_table(tmp_path, capsys):
    from irl_course.__main__ import main

    spec, out = tmp_path / "spec.json", tmp_path / "results.jsonl"
    spec.write_text(json.dumps({"target": "sweep_targets:quadratic", "settings": {"x": [1, 2]}, "seeds": 3}))
    assert main(["sweep", str(spec), "--out", str(out), "--backend", "serial", "--no-progress"]) == 0
    assert "6 trial(s): 6 ok, 0 failed" in capsys.readouterr().out
    assert main(["sweep-table", str(out), "--by", "x", "--metric", "value"]) == 0
    table = capsys.readouterr().out.splitlines()
    assert table[0].startswith("| x | n | value mean") and table[2].startswith("| 1 | 3 | 2 [")
    spec.write_text(json.dumps({"target": "sweep_targets:always_fails"}))
    assert main(["sweep", str(spec), "--out", str(tmp_path / "f.jsonl"), "--backend", "serial", "--no-progress"]) == 1
    assert "failed" in capsys.readouterr().out
    spec.write_text(json.dumps({"target": "sweep_targets:quadratic", "bad": 1}))
    assert main(["sweep", str(spec), "--out", str(out), "--backend", "serial"]) == 2
    assert "unknown spec key" in capsys.readouterr().err

"""The command line's conventions: --version, every subcommand in the top-level help, the program named as it
was invoked, and one line with exit 2 and nothing written for each bad `sweep` / `sweep-table` input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

import irl_course
from irl_course.__main__ import main


def _run(capsys, *argv):
    """(exit code, stdout, stderr) of ``python -m irl_course ARGV``, argparse's own exits included."""
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:
        code = exc.code
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def _one_line_error(code, err, *words):
    assert code == 2, (code, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1, lines
    for word in words:
        assert word in lines[0], (word, lines[0])


# -- help, version, program name ------------------------------------------------------------------------------
def test_version(capsys):
    code, out, _ = _run(capsys, "--version")
    assert code == 0 and out.strip() == f"irl_course {irl_course.__version__}"


def test_every_subcommand_is_in_the_top_level_help(capsys):
    code, out, _ = _run(capsys, "--help")
    assert code == 0
    for command in ("demo", "rlc", "calibrate", "sweep", "sweep-table", "capstone"):
        assert any(line.split()[:1] == [command] for line in out.splitlines()), f"{command} missing:\n{out}"
    assert "--version" in out


@pytest.mark.parametrize("argv0, prog", [("/usr/local/bin/irl-course", "irl-course"),
                                         ("/x/irl_course/__main__.py", "python -m irl_course")])
@pytest.mark.parametrize("command", [[], ["sweep"], ["sweep-table"]])
def test_the_program_is_named_as_invoked(capsys, monkeypatch, argv0, prog, command):
    monkeypatch.setattr(sys, "argv", [argv0])
    code, out, _ = _run(capsys, *command, "--help")
    assert code == 0 and out.startswith(f"usage: {' '.join([prog, *command])} ")
    other = "python -m irl_course" if prog == "irl-course" else "irl-course"
    assert other not in out.splitlines()[0]


def test_the_installed_script_names_itself():
    script = Path(sys.executable).with_name("irl-course")
    if not script.is_file():
        pytest.skip(f"no console script at {script} (the package is not installed with pip here)")
    done = subprocess.run([str(script), "--help"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and done.stdout.startswith("usage: irl-course ")
    assert "python -m irl_course" not in done.stdout


# -- sweep: bad --out ----------------------------------------------------------------------------------------
@pytest.fixture
def spec(tmp_path):
    path = tmp_path / "spec.json"
    path.write_text(json.dumps({"target": "sweep_targets:quadratic", "settings": {"x": [1, 2]}, "seeds": 2}))
    return path


def _files(folder):
    return sorted(p.relative_to(folder) for p in folder.rglob("*"))


def test_sweep_out_a_folder_is_refused(tmp_path, capsys, spec):
    (tmp_path / "runs").mkdir()
    before = _files(tmp_path)
    code, _, err = _run(capsys, "sweep", spec, "--out", tmp_path / "runs", "--backend", "serial", "--no-progress")
    _one_line_error(code, err, "is a folder")
    assert _files(tmp_path) == before


def test_sweep_out_in_a_missing_folder_is_refused(tmp_path, capsys, spec):
    code, _, err = _run(capsys, "sweep", spec, "--out", tmp_path / "nope" / "r.jsonl", "--backend", "serial",
                        "--no-progress")
    _one_line_error(code, err, "does not exist")
    assert not (tmp_path / "nope").exists()


@pytest.mark.parametrize("content", ["not records\n", '{"target": "x"}\n'])
def test_sweep_out_into_a_file_that_is_not_records_is_refused(tmp_path, capsys, spec, content):
    out = tmp_path / "notes.txt"
    out.write_text(content)
    code, _, err = _run(capsys, "sweep", spec, "--out", out, "--backend", "serial", "--no-progress")
    _one_line_error(code, err, "not a sweep records file")
    assert out.read_text() == content
    code, _, err = _run(capsys, "sweep", spec, "--out", spec, "--backend", "serial", "--no-progress")
    _one_line_error(code, err, "not a sweep records file")  # the spec itself


def test_sweep_bad_workers_is_one_line(tmp_path, capsys, spec):
    code, _, err = _run(capsys, "sweep", spec, "--out", tmp_path / "r.jsonl", "--workers", "-1", "--no-progress")
    _one_line_error(code, err, "workers")
    assert not (tmp_path / "r.jsonl").exists()


# -- sweep-table: bad input ----------------------------------------------------------------------------------
@pytest.fixture
def records(tmp_path, capsys, spec):
    out = tmp_path / "results.jsonl"
    assert main(["sweep", str(spec), "--out", str(out), "--backend", "serial", "--no-progress"]) == 0
    capsys.readouterr()
    return out


def test_sweep_table_of_a_folder_is_refused(tmp_path, capsys):
    code, _, err = _run(capsys, "sweep-table", tmp_path, "--metric", "value")
    _one_line_error(code, err, "folder")


def test_sweep_table_of_a_missing_or_empty_file_is_refused(tmp_path, capsys):
    code, _, err = _run(capsys, "sweep-table", tmp_path / "missing.jsonl", "--metric", "value")
    _one_line_error(code, err, "no such file")
    (tmp_path / "spec.toml").write_text('target = "m:f"\n')
    code, _, err = _run(capsys, "sweep-table", tmp_path / "spec.toml", "--metric", "value")
    _one_line_error(code, err, "holds no sweep records")


@pytest.mark.parametrize("n_boot", ["-5", "0"])
def test_sweep_table_n_boot_below_one_is_refused(capsys, records, n_boot):
    code, out, err = _run(capsys, "sweep-table", records, "--metric", "value", "--n-boot", n_boot)
    _one_line_error(code, err, "--n-boot")
    assert out == ""


def test_sweep_table_mistyped_metric_or_by_is_refused(capsys, records):
    code, out, err = _run(capsys, "sweep-table", records, "--by", "x", "--metric", "vlaue")
    _one_line_error(code, err, "--metric vlaue", "value")  # names the keys it has
    assert out == ""
    code, out, err = _run(capsys, "sweep-table", records, "--by", "xx", "--metric", "value")
    _one_line_error(code, err, "--by xx", "x")
    assert out == ""
    code, out, err = _run(capsys, "sweep-table", records, "--metric", "curve")
    _one_line_error(code, err, "--metric curve", "number")  # a list, not a number
    code, out, _ = _run(capsys, "sweep-table", records, "--by", "x,seed", "--metric", "success")
    assert code == 0 and out.startswith("| x | seed | n |")  # a boolean counts as 0 / 1; seed is a record field

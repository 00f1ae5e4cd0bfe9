"""Notebook checks that can fail: assertions instead of stored outputs, and the learner's strict nbval check.

Notebooks are stored without outputs (test_notebook_hygiene.py), so nbval has no reference to compare a
``# NBVAL_CHECK_OUTPUT`` cell with: it passes whatever the cell prints. A number a notebook relies on is
checked by an ``assert`` in the cell instead. A learner's solved notebook does carry outputs, and
``pytest --nbval exercises/NN_topic.ipynb`` (strict) compares every cell with them.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import nbformat
import pytest
from nbclient import NotebookClient
from nbval.plugin import find_comment_markers, find_metadata_tags
from notebook_runner import ROOT, errors, execute

NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb")) + sorted((ROOT / "exercises").rglob("*.ipynb"))


def output_checks_without_reference(nb) -> list[int]:
    """Indices of cells nbval would compare (``NBVAL_CHECK_OUTPUT`` marker or tag) that store no output."""
    found = []
    for index, cell in enumerate(nb.cells):
        if cell.cell_type != "code":
            continue
        options = dict(find_comment_markers(cell.source)) | dict(find_metadata_tags(cell.metadata))
        if options.get("check") and not cell.get("outputs") and cell.get("execution_count") is None:
            found.append(index)
    return found


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_output_check_without_a_stored_output(path):
    nb = nbformat.read(path, as_version=4)
    cells = output_checks_without_reference(nb)
    assert not cells, (f"{path.name}: cells {cells} are marked NBVAL_CHECK_OUTPUT but the notebook stores no outputs, "
                       "so nbval compares them with nothing; assert the number in the cell instead")


def test_the_output_check_guard_sees_markers_and_tags():
    cell = nbformat.v4.new_code_cell
    nb = nbformat.v4.new_notebook(cells=[
        cell("# NBVAL_CHECK_OUTPUT\nprint(1)"),
        cell("print(2)", metadata={"tags": ["nbval-check-output"]}),
        cell("# NBVAL_IGNORE_OUTPUT\nprint(3)"),
        cell("print(4)"),
    ])
    assert output_checks_without_reference(nb) == [0, 1]
    nb.cells[0].outputs = [nbformat.v4.new_output("stream", name="stdout", text="1\n")]
    nb.cells[0].execution_count = 1
    assert output_checks_without_reference(nb) == [1]  # a stored reference is something to compare with


# --- chapter 08: a wrong number fails the notebook -------------------------------------------------------

CH08 = ROOT / "notebooks" / "08_rl_complexity.ipynb"
CH08_CHECKS = {"64b3bbc7": "Tables 4.3-4.7", "505b2060": "Table 4.8", "7bc5f3b6": "Table 4.9"}
PLANT_A_WRONG_SCORE = """\
from importlib import resources
data = json.loads(resources.files("irl_course").joinpath("data", "rlc_use_cases.json").read_text())
data["use_cases"][0]["scores"]["reward"] = 4          # I-PP 1: reward 3 -> 4, a changed score
cases = rlc.parse_use_cases(json.dumps(data))
dmri1 = next(c for c in cases if c.name == "DMRI 1")"""


def test_chapter_08_fails_when_a_score_is_wrong(tmp_path):
    """Run chapter 08 up to Table 4.9 (figures left out), then change one score and rerun the three table cells:
    each of them must fail. Before the plant the same cells pass, in the same kernel."""
    nb = nbformat.read(CH08, as_version=4)
    ids = [c.id for c in nb.cells]
    keep = [c for c in nb.cells[:ids.index("7bc5f3b6") + 1] if "NBVAL_IGNORE_OUTPUT" not in c.source]
    reruns = []
    for cid in CH08_CHECKS:
        again = nbformat.v4.new_code_cell(nb.cells[ids.index(cid)].source)
        again.id = f"planted-{cid}"
        reruns.append(again)
    plant = nbformat.v4.new_code_cell(PLANT_A_WRONG_SCORE)
    plant.id = "plant"
    nb.cells = keep + [plant] + reruns
    nbformat.write(nb, tmp_path / CH08.name)

    ran = execute(tmp_path / CH08.name, timeout=120)
    for cell in ran.cells:
        if cell.cell_type != "code":
            continue
        if cell.id.startswith("planted-"):
            what = CH08_CHECKS[cell.id.removeprefix("planted-")]
            assert errors(cell), f"the {what} cell passed with a wrong score"
            assert errors(cell)[0].ename == "AssertionError", errors(cell)[0]
        else:
            assert not errors(cell), f"cell {cell.id} failed before the plant: {errors(cell)[0].evalue}"


# --- the learner's check: strict nbval on a solved exercise notebook ------------------------------------

STRICT = ["08_rl_complexity.ipynb"]


@pytest.mark.parametrize("name", STRICT)
def test_strict_nbval_passes_on_a_solved_exercise_notebook(tmp_path, name):
    """What a learner has after solving an exercise and saving it from Jupyter: the notebook with its outputs.

    The check is run as the README says (``pytest --nbval exercises/NN.ipynb``, no other option) in a copy of the
    repository's layout (pyproject.toml, exercises/conftest.py), with a broken "python3" kernel spec first on
    JUPYTER_PATH, as a kernel installed outside the venv would be: exercises/conftest.py must pick the venv's
    Python anyway. A second copy with one stored check output changed must fail, so strict mode compares.
    (``--nbval-lax`` checks a subset of what strict mode checks: errors, and the cells marked for comparison.)"""
    shutil.copy(ROOT / "pyproject.toml", tmp_path)
    (tmp_path / "exercises").mkdir()
    shutil.copy(ROOT / "exercises" / "conftest.py", tmp_path / "exercises")
    nb = nbformat.read(ROOT / "exercises" / "solutions" / name, as_version=4)
    NotebookClient(nb, timeout=300, kernel_name="python3",
                   resources={"metadata": {"path": str(tmp_path / "exercises")}}).execute()
    nbformat.write(nb, tmp_path / "exercises" / name)
    checked = next(c for c in nb.cells if c.cell_type == "code" and "\u2714" in "".join(
        o.get("text", "") for o in c.outputs))
    checked.outputs[0].text = checked.outputs[0].text.replace("all ", "all but one of ")
    nbformat.write(nb, tmp_path / "exercises" / f"tampered_{name}")

    kernels = tmp_path / "elsewhere" / "kernels" / "python3"
    kernels.mkdir(parents=True)
    (kernels / "kernel.json").write_text('{"argv": ["/nonexistent/python3", "-m", "ipykernel_launcher", "-f", '
                                         '"{connection_file}"], "display_name": "Python 3", "language": "python"}')
    env = {**os.environ, "JUPYTER_PATH": str(tmp_path / "elsewhere")}
    env.pop("PYTEST_ADDOPTS", None)
    run = subprocess.run([sys.executable, "-m", "pytest", "--nbval", "-p", "no:cacheprovider", "-rfE",
                          f"exercises/{name}", f"exercises/tampered_{name}"],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    problems = [line for line in run.stdout.splitlines() if line.startswith(("FAILED", "ERROR"))]
    assert len(problems) == 1 and problems[0].startswith(f"FAILED exercises/tampered_{name}::Cell "), \
        run.stdout[-4000:] + run.stderr[-2000:]
    assert "Cell outputs differ" in run.stdout and run.returncode == 1

"""Meta-tests for the exercises: solutions pass every check, stubs fail every check, and the
learner notebooks are exactly what the generator makes from the solutions."""

from __future__ import annotations

import nbformat
import numpy as np
import pytest
from notebook_runner import ROOT, errors, execute, is_check_cell, stdout

from irl_course import exercises

SOLUTIONS = exercises.solution_paths(ROOT)


def test_there_are_exercises():
    assert SOLUTIONS, "no solution notebooks found under exercises/solutions/"


def test_learner_notebooks_are_in_sync_with_solutions():
    problems = exercises.out_of_sync(ROOT)
    assert not problems, "\n".join(problems) + "\nrun: python -m irl_course.exercises build"


@pytest.mark.parametrize("path", SOLUTIONS, ids=lambda p: p.stem)
def test_solution_notebook_passes_every_check(path):
    nb = execute(path)
    checks = [c for c in nb.cells if is_check_cell(c)]
    solved = [c for c in nb.cells if c.cell_type == "code" and "# BEGIN SOLUTION" in c.source]
    assert len(checks) >= len(solved) > 0, f"{path.name}: {len(solved)} solution cells but {len(checks)} check cells"
    for index, cell in enumerate(nb.cells):
        assert not errors(cell), f"{path.name} cell {index} failed: {errors(cell)[0].evalue}"
    for cell in checks:
        assert "\u2714" in stdout(cell), f"check cell did not report a pass:\n{cell.source}"


@pytest.mark.parametrize("path", SOLUTIONS, ids=lambda p: p.stem)
def test_stub_notebook_fails_every_check_helpfully(path):
    nb = execute(exercises.learner_path(path))
    checks = [c for c in nb.cells if is_check_cell(c)]
    assert checks
    for cell in checks:
        errs = errors(cell)
        assert errs, f"check passed on the unsolved stub:\n{cell.source}"
        assert errs[0].ename == "ExerciseCheckFailed", f"stub crashed instead of failing cleanly: {errs[0].ename}"
        assert "not implemented yet" in errs[0].evalue
    for index, cell in enumerate(nb.cells):  # only check cells may fail: the rest is set-up
        if not is_check_cell(cell):
            assert not errors(cell), f"{path.name} cell {index} (not a check) failed on the stub"


def test_strip_solutions_keeps_indentation_and_rest_of_cell():
    src = "def f(x):\n    '''doc'''\n    # BEGIN SOLUTION\n    return x + 1\n    # END SOLUTION\n\nprint(f)"
    out = exercises.strip_solutions(src)
    assert "return x + 1" not in out
    assert "    raise NotImplementedError" in out and "'''doc'''" in out and out.endswith("print(f)")


@pytest.mark.parametrize("src, message", [
    ("# BEGIN SOLUTION\nx = 1\n", "never closed"),
    ("x = 1\n# END SOLUTION\n", "without BEGIN"),
    ("# BEGIN SOLUTION\n# BEGIN SOLUTION\n# END SOLUTION\n", "inside another"),
])
def test_strip_solutions_rejects_broken_markers(src, message):
    with pytest.raises(ValueError, match=message):
        exercises.strip_solutions(src)


def test_a_notebook_without_solution_regions_is_rejected():
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("x = 1")])
    with pytest.raises(ValueError, match="no '# BEGIN SOLUTION'"):
        exercises.learner_notebook(nb)


def test_sync_check_notices_an_edited_learner_notebook(tmp_path):
    (tmp_path / "exercises" / "solutions").mkdir(parents=True)
    sol = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("def f():\n    # BEGIN SOLUTION\n    return 1\n    # END SOLUTION")])
    nbformat.write(sol, tmp_path / "exercises" / "solutions" / "99_x.ipynb")
    assert exercises.out_of_sync(tmp_path) == [f"{tmp_path / 'exercises' / '99_x.ipynb'} is missing"]
    exercises.build(tmp_path)
    assert exercises.out_of_sync(tmp_path) == []
    learner = nbformat.read(tmp_path / "exercises" / "99_x.ipynb", as_version=4)
    learner.cells[0].source += "\n# edited"
    nbformat.write(learner, tmp_path / "exercises" / "99_x.ipynb")
    assert "differs" in exercises.out_of_sync(tmp_path)[0]


# -- every failure names its exercise ----------------------------------------------------------
def _checks_used_by_the_notebooks():
    """(module, check name) for every ``check.NAME(...)`` in the solution notebooks of chapters 01-10."""
    import importlib
    import re

    found = []
    for path in SOLUTIONS:
        if path.name.startswith("11_"):
            continue
        nb = nbformat.read(path, as_version=4)
        source = "\n".join(c.source for c in nb.cells if c.cell_type == "code")
        module = re.search(r"from irl_course\.checks import (ch\d\d) as check", source)
        assert module, f"{path.name} does not import its check module as `check`"
        mod = importlib.import_module(f"irl_course.checks.{module.group(1)}")
        for name in sorted(set(re.findall(r"^\s*check\.(\w+)\(", source, re.M))):
            found.append((mod, name))
    return found


CHECKS_USED = _checks_used_by_the_notebooks()


def test_every_check_knows_its_exercise():
    assert len(CHECKS_USED) > 30
    labels = [getattr(mod, name).exercise for mod, name in CHECKS_USED]   # AttributeError: not decorated
    assert len(set(labels)) == len(labels), "two checks carry the same exercise label"


@pytest.mark.parametrize("mod,name", CHECKS_USED, ids=lambda x: getattr(x, "__name__", str(x)).split(".")[-1])
def test_failures_start_with_the_exercise_number_and_title(mod, name):
    from irl_course.checks import ExerciseCheckFailed

    check = getattr(mod, name)

    def stub(*args, **kwargs):
        raise NotImplementedError

    class Odd:  # a return value no check can use: the check's own code trips over it
        def __getattr__(self, attr):
            raise RuntimeError("odd object")

    def odd(*args, **kwargs):
        return Odd()

    for learner in (stub, odd):
        with pytest.raises(ExerciseCheckFailed) as info:
            check(learner)
        message = str(info.value)
        assert message.startswith(check.exercise + ": "), message
        assert message.count("Exercise ") == 1, f"the label is repeated: {message}"


def test_the_decorator_labels_a_failure_raised_without_the_label():
    from irl_course.checks import ExerciseCheckFailed, exercise

    @exercise("Exercise 9.9 (demo)")
    def check(fn):
        raise ExerciseCheckFailed("bare message")

    with pytest.raises(ExerciseCheckFailed, match=r"^Exercise 9\.9 \(demo\): bare message$"):
        check(None)
    with pytest.raises(ValueError, match="label"):
        exercise("5.5 soft target")


def test_greedy_action_understands_q_values_distributions_and_plain_functions():
    import torch

    from irl_course.checks import greedy_action
    from irl_course.deep.distributions import CategoricalDist

    obs = np.zeros(4, dtype=np.float32)
    assert greedy_action(lambda o: torch.tensor([[0.1, 0.7, 0.2]]), obs) == 1           # Q-values (1, n)
    assert greedy_action(lambda o: CategoricalDist(torch.tensor([[0.0, -1.0, 3.0]])), obs) == 2
    assert greedy_action(lambda o: 1, obs) == 1                                            # an action

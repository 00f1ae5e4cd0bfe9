"""Generate the learner's exercise notebooks from the solution notebooks, and check they agree.

Solution notebooks live in ``exercises/solutions/``. Inside a code cell, the reference answer sits
between two marker lines::

    def discounted_return(rewards, gamma):
        # BEGIN SOLUTION
        ...
        # END SOLUTION

The learner's notebook (``exercises/<same name>``) is the solution notebook with each such region
replaced by ``raise NotImplementedError`` at the same indentation, and with every output cleared.
Nothing else may differ, which ``python -m irl_course.exercises check`` (and the test suite) verify.

    python -m irl_course.exercises build    # write exercises/*.ipynb from exercises/solutions/
    python -m irl_course.exercises check    # exit 1 if any learner notebook is out of date
"""

from __future__ import annotations

import argparse
import copy
import re
import sys
from pathlib import Path

import nbformat

BEGIN = re.compile(r"^(?P<indent>\s*)# BEGIN SOLUTION\s*$")
END = re.compile(r"^\s*# END SOLUTION\s*$")
STUB = "{indent}# YOUR CODE HERE\n{indent}raise NotImplementedError"


def strip_solutions(source: str, *, where: str = "cell") -> str:
    """Replace each BEGIN/END SOLUTION region of ``source`` with a NotImplementedError stub."""
    out, indent = [], None
    for number, line in enumerate(source.splitlines(), start=1):
        if BEGIN.match(line):
            if indent is not None:
                raise ValueError(f"{where}, line {number}: BEGIN SOLUTION inside another solution region")
            indent = BEGIN.match(line).group("indent")
            out.append(STUB.format(indent=indent))
        elif END.match(line):
            if indent is None:
                raise ValueError(f"{where}, line {number}: END SOLUTION without BEGIN SOLUTION")
            indent = None
        elif indent is None:
            out.append(line)
    if indent is not None:
        raise ValueError(f"{where}: BEGIN SOLUTION is never closed by END SOLUTION")
    return "\n".join(out)


def learner_notebook(solution: nbformat.NotebookNode, *, name: str = "notebook") -> nbformat.NotebookNode:
    """The learner's version of a solution notebook: solutions stubbed, outputs cleared."""
    nb = copy.deepcopy(solution)
    n_regions = 0
    for index, cell in enumerate(nb.cells):
        if cell.cell_type != "code":
            continue
        n_regions += sum(1 for line in cell.source.splitlines() if BEGIN.match(line))
        cell.source = strip_solutions(cell.source, where=f"{name}, cell {index}")
        cell.outputs = []
        cell.execution_count = None
        cell.metadata.pop("execution", None)
    if n_regions == 0:
        raise ValueError(f"{name} has no '# BEGIN SOLUTION' region: nothing for the learner to do")
    return nb


def solution_paths(root: Path) -> list[Path]:
    return sorted((root / "exercises" / "solutions").glob("*.ipynb"))


def learner_path(solution_path: Path) -> Path:
    return solution_path.parent.parent / solution_path.name


def build(root: Path) -> list[Path]:
    written = []
    for path in solution_paths(root):
        nb = learner_notebook(nbformat.read(path, as_version=4), name=path.name)
        target = learner_path(path)
        nbformat.write(nb, target)
        written.append(target)
    return written


def out_of_sync(root: Path) -> list[str]:
    """A line per learner notebook that is missing or differs from what ``build`` would write."""
    problems = []
    for path in solution_paths(root):
        expected = learner_notebook(nbformat.read(path, as_version=4), name=path.name)
        target = learner_path(path)
        if not target.exists():
            problems.append(f"{target} is missing")
            continue
        actual = nbformat.read(target, as_version=4)
        want = [(c.cell_type, c.source) for c in expected.cells]
        have = [(c.cell_type, c.source) for c in actual.cells]
        if want != have:
            differ = next((i for i, (w, h) in enumerate(zip(want, have)) if w != h), min(len(want), len(have)))
            problems.append(f"{target} differs from its solution notebook at cell {differ}")
        elif any(c.get("outputs") for c in actual.cells if c.cell_type == "code"):
            problems.append(f"{target} has stored outputs")
    return problems


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m irl_course.exercises", description=__doc__.split("\n")[0])
    parser.add_argument("command", choices=["build", "check"])
    parser.add_argument("--root", type=Path, default=Path.cwd(), help="repository root (default: current folder)")
    args = parser.parse_args(argv)
    if not solution_paths(args.root):
        print(f"no solution notebooks under {args.root / 'exercises' / 'solutions'}", file=sys.stderr)
        return 2
    if args.command == "build":
        for path in build(args.root):
            print(f"wrote {path}")
        return 0
    problems = out_of_sync(args.root)
    for line in problems:
        print(line, file=sys.stderr)
    if problems:
        print("run: python -m irl_course.exercises build", file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())

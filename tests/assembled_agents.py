"""The solution of an "assemble the agent" exercise, taken from its solution notebook, so the meta-tests train
exactly the loop a learner is shown."""

from __future__ import annotations

import nbformat
from notebook_runner import ROOT


def solution_function(notebook: str, name: str, *, replace: tuple[str, str] | None = None):
    """Execute the solution notebook's code cells up to the one defining ``name`` (check cells skipped) and
    return the function. ``replace=(old, new)`` plants a bug: ``old``, which must occur once in the cell defining
    ``name``, becomes ``new`` there."""
    nb = nbformat.read(ROOT / "exercises" / "solutions" / notebook, as_version=4)
    namespace: dict = {}
    for cell in nb.cells:
        if cell.cell_type != "code" or cell.source.lstrip().startswith("check."):
            continue
        source = cell.source
        if replace is not None and f"def {name}(" in source:
            assert source.count(replace[0]) == 1, f"{replace[0]!r} does not occur once in {notebook}'s {name}"
            source = source.replace(*replace)
        exec(compile(source, f"{notebook}:{name}", "exec"), namespace)
        if name in namespace:
            return namespace[name]
    raise LookupError(f"{notebook} defines no {name}")

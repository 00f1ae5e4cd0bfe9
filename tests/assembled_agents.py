"""The solution of an "assemble the agent" exercise, taken from its solution notebook, so the meta-tests train
exactly the loop a learner is shown."""

from __future__ import annotations

import nbformat

from notebook_runner import ROOT


def solution_function(notebook: str, name: str):
    """Execute the solution notebook's code cells up to the one defining ``name`` (check cells skipped) and
    return the function."""
    nb = nbformat.read(ROOT / "exercises" / "solutions" / notebook, as_version=4)
    namespace: dict = {}
    for cell in nb.cells:
        if cell.cell_type != "code" or cell.source.lstrip().startswith("check."):
            continue
        exec(compile(cell.source, f"{notebook}:{name}", "exec"), namespace)
        if name in namespace:
            return namespace[name]
    raise LookupError(f"{notebook} defines no {name}")

"""Notebooks are source: small, no stored outputs, valid, and one per chapter."""

import json

import pytest
from notebook_runner import ROOT

NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb")) + sorted((ROOT / "exercises").rglob("*.ipynb"))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: str(p.relative_to(ROOT)))
def test_notebook_is_small_and_has_no_outputs(path):
    assert path.stat().st_size < 200_000, f"{path.name} is {path.stat().st_size} bytes"
    nb = json.loads(path.read_text())
    stored = [i for i, c in enumerate(nb["cells"]) if c["cell_type"] == "code" and (c.get("outputs") or c.get("execution_count"))]
    assert not stored, f"{path.name} has stored outputs in cells {stored}: clear them before committing"


def test_chapter_notebooks_are_numbered():
    names = [p.name for p in (ROOT / "notebooks").glob("*.ipynb")]
    assert "00_start_here.ipynb" in names
    assert all(name[:2].isdigit() and name[2] == "_" for name in names), names

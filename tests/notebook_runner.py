"""Execute a notebook in a fresh kernel (the venv's own Python) and report cell by cell."""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

import nbformat
from nbclient import NotebookClient

ROOT = Path(__file__).resolve().parent.parent
CHECK_CALL = re.compile(r"^\s*check\.\w+\(", re.M)

# Look for kernel specs in this venv first, so "python3" is this interpreter (jupyter_client swaps a
# spec's bare "python" for sys.executable) even when a user-level kernel spec exists elsewhere.
os.environ["JUPYTER_PATH"] = os.pathsep.join(
    [str(Path(sys.prefix) / "share" / "jupyter")] + [p for p in os.environ.get("JUPYTER_PATH", "").split(os.pathsep) if p])


def execute(path: Path, *, timeout: int = 600) -> nbformat.NotebookNode:
    """Run every cell even after an error (like nbval), in the repository root."""
    nb = nbformat.read(path, as_version=4)
    NotebookClient(nb, timeout=timeout, kernel_name="python3", allow_errors=True,
                   resources={"metadata": {"path": str(ROOT)}}).execute()
    return nb


def is_check_cell(cell) -> bool:
    return cell.cell_type == "code" and bool(CHECK_CALL.search(cell.source))


def errors(cell) -> list:
    return [o for o in cell.get("outputs", []) if o.output_type == "error"]


def stdout(cell) -> str:
    return "".join(o.get("text", "") for o in cell.get("outputs", []) if o.output_type == "stream")

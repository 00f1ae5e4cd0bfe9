"""The shipped grid's results file: where it lives, and reading it back with its checks.

``python -m benchmarks.make_capstone_results`` writes it; :mod:`~irl_course.capstone.grid` summarises it,
and the chapter, the tour and the held-out tasks read it (:func:`load_results`)."""

from __future__ import annotations

import json
from pathlib import Path

RESULTS_PATH = Path(__file__).resolve().parents[1] / "data" / "capstone_results.json"


def load_results(path=RESULTS_PATH) -> dict:
    """The shipped grid results (``python -m benchmarks.make_capstone_results`` writes them): a dict with
    ``trials`` (one dict per method x N x seed), ``summary`` (``grid.summarise`` rows), ``human`` and ``meta``.
    Plain JSON; checked for the keys and the value ranges the chapter reads."""
    data = json.loads(Path(path).read_text(encoding="utf-8"))
    if not isinstance(data, dict) or not {"trials", "summary", "human", "meta"} <= set(data):
        raise ValueError(f"{path}: not a capstone results file (needs trials, summary, human, meta)")
    for i, t in enumerate(data["trials"]):
        missing = {"method", "viapoints", "seed", "success_rate", "frechet"} - set(t)
        if missing:
            raise ValueError(f"{path}: trial {i} lacks {sorted(missing)}")
        if not 0.0 <= t["success_rate"] <= 1.0 or not 0.0 <= t["frechet"] < 5.0:
            raise ValueError(f"{path}: trial {i} has success_rate {t['success_rate']} (must be in [0, 1]) or "
                             f"Fréchet {t['frechet']} m (metres, below 5)")
    return data

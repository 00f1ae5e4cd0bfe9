"""Made-up trial functions for tests/test_sweep.py, importable by worker processes (``sweep_targets:NAME``)."""

import os
from pathlib import Path

import numpy as np


def _count(log: str | None, line: str) -> None:
    if log:
        with open(log, "a") as handle:
            handle.write(line + "\n")


def quadratic(*, x, scale=1.0, seed, log=None):
    """A deterministic 'result' with numpy types in it, and one line in ``log`` per call."""
    _count(log, f"quadratic x={x} seed={seed}")
    value = scale * x * x + seed
    return {"value": np.float64(value), "success": bool(value > 2), "curve": np.arange(3) * x}


def always_fails(*, seed, log=None):
    _count(log, f"always_fails seed={seed}")
    raise ValueError(f"boom at seed {seed}")


def fails_once(*, seed, marker_dir):
    """Fails on its first call for a seed and succeeds on the second (a marker file remembers)."""
    marker = Path(marker_dir) / f"seed{seed}"
    if not marker.exists():
        marker.write_text("tried")
        raise RuntimeError("transient failure")
    return {"value": seed}


def not_a_dict(*, seed):
    return [seed]


def crashes_process(*, seed):
    """Kills its worker process outright, as a segfault or an out-of-memory kill would."""
    os._exit(3)

"""Helpers for benchmark scripts: timing and the JSON line format."""

from __future__ import annotations

import json
import os
import platform
import time
from typing import Callable


def machine() -> dict:
    import numpy as np

    return {"python": platform.python_version(), "numpy": np.__version__, "cpus": os.cpu_count(),
            "processor": platform.machine()}


def time_per_call(fn: Callable[[], object], *, min_time: float = 0.5, repeats: int = 5) -> float:
    """Best-of-``repeats`` seconds per call, each repeat running ``fn`` for at least ``min_time`` s."""
    fn()  # warm-up
    n, best = 1, float("inf")
    while True:  # find a call count that takes at least min_time
        start = time.perf_counter()
        for _ in range(n):
            fn()
        elapsed = time.perf_counter() - start
        if elapsed >= min_time:
            break
        n *= 2
    best = elapsed / n
    for _ in range(repeats - 1):
        start = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, (time.perf_counter() - start) / n)
    return best


def emit(record: dict) -> None:
    print(json.dumps({**record, "machine": machine()}), flush=True)
